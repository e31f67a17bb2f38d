"""Play many episodes in lockstep: one batched victim (and adversary) policy call per step.

This is the evaluation hot loop shared by training-time evaluation and the runner's workers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from advtest.envs.core import Match, push_victim_frames
from advtest.envs.state_obs import observation_mode, state_observation
from advtest.scenario.layout import Layout
from advtest.spaces import (
    ACTION_HIGH,
    ACTION_LOW,
    adversary_observation_space,
    to_controls_batch,
    victim_observation_space,
)

_V_SPACE = victim_observation_space()
_A_SPACE = adversary_observation_space()


@dataclass
class Finished:
    """A finished episode: its key (e.g. index), its match, and a fault if one occurred."""

    key: Any
    match: Match


def _actions(predictor: Any, obs: np.ndarray) -> np.ndarray:
    actions, _ = predictor.predict(obs, deterministic=True)
    return np.asarray(actions, dtype=np.float32).reshape(len(obs), -1)


def play_lockstep(
    jobs: Iterable[tuple[Any, Layout]],
    victim: Any,
    adversary: Any | None = None,
    *,
    batch: int = 16,
    on_reset: Callable[[Any, Layout], None] | None = None,
    block_variants: bool = False,
) -> Iterator[Finished]:
    """Play ``(key, layout)`` jobs, up to ``batch`` at once, yielding each as it ends.

    A policy action that is NaN, inf or outside the action box ends that episode as a
    ``policy_fault`` (see ``Match.fault``); the others go on.
    """
    pending = iter(jobs)
    active: list[tuple[Any, Match]] = []

    def refill() -> None:
        while len(active) < batch:
            try:
                key, layout = next(pending)
            except StopIteration:
                return
            if on_reset is not None:
                on_reset(key, layout)
            active.append((key, Match(layout, block_variants=block_variants)))

    state_mode = observation_mode(victim) == "state"
    refill()
    while active:
        if state_mode:  # a planner that reads privileged state (advtest.envs.state_obs)
            v_obs = np.stack([state_observation(m) for _, m in active])
        else:
            v_obs = np.stack([m.victim_observation() for _, m in active])
            np.clip(v_obs, _V_SPACE.low, _V_SPACE.high, out=v_obs)
        v_act = _actions(victim, v_obs)
        # Every adversary of every episode acts: one batched call over all of them, each row
        # from that adversary's own O_A.
        rows_of: list[tuple[int, int]] = [
            (i, j) for i, (_, m) in enumerate(active) for j in range(len(m.world.adversaries))
        ]
        adv_actions_of: dict[int, list[np.ndarray]] = {}
        if adversary is not None and rows_of:
            a_obs = np.stack([active[i][1].adversary_observation(j) for i, j in rows_of])
            np.clip(a_obs, _A_SPACE.low, _A_SPACE.high, out=a_obs)
            if hasattr(adversary, "predict_for"):  # per-episode driver streams
                rows = adversary.predict_for([(active[i][0], j) for i, j in rows_of], a_obs,
                                             active[0][1].layout.episode.dt_s)
            else:
                rows = _actions(adversary, a_obs)
            for (i, _), row in zip(rows_of, rows, strict=True):
                adv_actions_of.setdefault(i, []).append(row)
        still: list[tuple[Any, Match]] = []
        healthy: list[int] = []
        for i, (_, match) in enumerate(active):
            fault = _fault(v_act[i], "victim")
            for j, row in enumerate(adv_actions_of.get(i, [])):
                fault = fault or _fault(row, "adversary" if j == 0 else f"adversary {j}")
            if fault:
                match.fault(fault)
            else:
                healthy.append(i)
        # Physical controls of the healthy matches' rows at once (each of shape (4,), after
        # _fault clipped it in place); a faulted match's rows, of any shape, are left out.
        v_ctrl = to_controls_batch(v_act[healthy]) if healthy else []
        a_rows = [row for i in healthy for row in adv_actions_of.get(i, [])]
        a_ctrl = iter(to_controls_batch(np.stack(a_rows)) if a_rows else [])
        stepped: list[Match] = []
        for controls, i in zip(v_ctrl, healthy, strict=True):
            match = active[i][1]
            match.step(controls, [next(a_ctrl) for _ in adv_actions_of.get(i, [])],
                       defer_victim_frame=True, physical=True)
            stepped.append(match)
        push_victim_frames(stepped)
        for key, match in active:
            if match.done:
                yield Finished(key, match)
            else:
                still.append((key, match))
        active[:] = still
        refill()


_LOW, _HIGH = ACTION_LOW.tolist(), ACTION_HIGH.tolist()


def _fault(action: np.ndarray, who: str) -> str | None:
    """A policy fault: a wrong shape, NaN or inf.

    Finite out-of-range values are clipped into the box in place, as the victim contract says
    (``advtest spec victim``).
    """
    if action.shape != (4,):
        return f"{who} action has shape {action.shape}, expected (4,)"
    values = action.tolist()
    if all(lo <= v <= hi for v, lo, hi in zip(values, _LOW, _HIGH, strict=True)):
        return None  # the common, healthy case (NaN fails every comparison, so it falls through)
    if not np.all(np.isfinite(action)):
        return f"{who} action is not finite: {values}"
    np.clip(action, ACTION_LOW, ACTION_HIGH, out=action)
    return None
