"""A batched adversarial training env: one process steps B matches, exposed as an SB3 ``VecEnv``.

The per-env Python glue of ``SubprocVecEnv`` (a pipe round trip per step, one victim forward
pass per env) dominated adversary training. Here the frozen victim's forward pass runs once per
step over all B matches (``predict`` on a ``(B, 120)`` batch), as do observation clipping and
reward assembly; each match still steps its own pymunk world. Episodes reset automatically, with
SB3's conventions (``terminal_observation`` and ``TimeLimit.truncated`` in the info).

Semantics per match are those of ``AdversarialParkingEnv`` (same rewards, same co-policy for
adversaries 1..n), and a match's layout seed comes from the vec env's seed and a per-slot
counter, so a run is reproducible.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from advtest.envs.core import Match, SafeReward, adversary_reward, push_victim_frames
from advtest.envs.scenarios import ScenarioLike, layout_factory
from advtest.spaces import (
    ACTION_HIGH,
    ACTION_LOW,
    action_space,
    adversary_observation_space,
    to_controls,
    to_controls_batch,
    victim_observation_space,
)


class _MatchIndices:
    """``indices`` handling shared by the batched vec envs: every match is one env, none wrapped."""

    num_envs: int

    def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
        """No match is wrapped."""
        return [False] * len(self._indices(indices))

    def _indices(self, indices: Any) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)


class BatchedAdversarialVecEnv(_MatchIndices, VecEnv):
    """B adversarial matches in lockstep, one batched victim call per step.

    Args:
        num_envs: B, the number of matches.
        victim: The frozen victim (``predict`` on a batch).
        scenario: Scenario (path, shipped stem, spec or ``seed -> Layout`` factory).
        reward_mode: ``zero_sum`` or ``safe``.
        seed: Base seed of the layout draws.
        slots: The slot number of each match in the layout draws (default ``0..B-1``); a
            worker of ``ProcessBatchedVecEnv`` plays its share of the slots, so that the
            matches are those of one process with all of them.
        safe_reward: The ``safe`` mode's weights (default the paper's; see ``SafeReward``).
    """

    def __init__(self, num_envs: int, victim: Any, scenario: ScenarioLike = "adjacent_exit",
                 reward_mode: str = "zero_sum", seed: int = 0,
                 slots: Sequence[int] | None = None,
                 safe_reward: SafeReward | None = None) -> None:
        if reward_mode not in ("zero_sum", "safe"):
            raise ValueError(f"reward_mode must be 'zero_sum' or 'safe', got {reward_mode!r}")
        self.render_mode = None
        super().__init__(num_envs, adversary_observation_space(), action_space())
        self.victim = victim
        self.reward_mode = reward_mode
        self.safe_reward = safe_reward or SafeReward()
        self.co_policy: Any = None
        self._factory, self.scenario_label = layout_factory(scenario)
        self._v_space = victim_observation_space()
        self._a_space = adversary_observation_space()
        self._seed = int(seed)
        self._slots = list(range(num_envs)) if slots is None else [int(i) for i in slots]
        if len(self._slots) != num_envs:
            raise ValueError(f"{len(self._slots)} slots for {num_envs} matches")
        self._draws = np.zeros(num_envs, dtype=np.int64)
        self._actions: np.ndarray | None = None
        self.matches: list[Match] = [self._new_match(i) for i in range(num_envs)]

    # -- helpers ---------------------------------------------------------------------------
    def _new_match(self, i: int) -> Match:
        seq = np.random.SeedSequence([self._seed, self._slots[i], int(self._draws[i])])
        self._draws[i] += 1
        layout = self._factory(int(seq.generate_state(1)[0] >> 1))
        if not layout.adversaries:
            raise ValueError(f"scenario {layout.scenario!r} has no adversary to train")
        return Match(layout, record=False)  # no trajectory: training reads none

    def _obs(self, match: Match, index: int = 0) -> np.ndarray:
        obs = match.adversary_observation(index)
        return np.clip(obs, self._a_space.low, self._a_space.high, out=obs)

    def set_co_policy(self, policy: Any) -> None:
        """The policy for adversaries 1..n of every match (parameter sharing)."""
        self.co_policy = policy

    # -- VecEnv API --------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Observations of the current matches (fresh ones after ``seed``)."""
        return np.stack([self._obs(m) for m in self.matches])

    def step_async(self, actions: np.ndarray) -> None:
        """Store the learners' actions."""
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """One step of every match; finished ones restart."""
        assert self._actions is not None, "step_async first"
        actions = np.clip(np.nan_to_num(self._actions), ACTION_LOW, ACTION_HIGH)
        v_obs = np.stack([m.victim_observation() for m in self.matches])
        np.clip(v_obs, self._v_space.low, self._v_space.high, out=v_obs)
        v_act, _ = self.victim.predict(v_obs, deterministic=True)
        v_act = np.clip(np.nan_to_num(np.asarray(v_act, np.float32)).reshape(self.num_envs, -1),
                        ACTION_LOW, ACTION_HIGH)
        others = self._co_actions()
        obs = np.empty((self.num_envs, *self._a_space.shape), dtype=np.float32)
        rewards = np.empty(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = []
        v_ctrl, a_ctrl = to_controls_batch(v_act), to_controls_batch(actions)
        outcomes = [match.step(v_ctrl[i], [a_ctrl[i], *map(to_controls, others.get(i, ()))],
                               defer_victim_frame=True, physical=True)
                    for i, match in enumerate(self.matches)]
        push_victim_frames(self.matches)
        for i, (match, outcome) in enumerate(zip(self.matches, outcomes, strict=True)):
            rewards[i] = adversary_reward(outcome, self.reward_mode, self.safe_reward)
            if match.done:
                dones[i] = True
                info = match.info()
                info["terminal_observation"] = self._obs(match)
                info["TimeLimit.truncated"] = bool(outcome.truncated and not outcome.terminated)
                info["episode"] = {"r": float("nan"), "l": match.steps}
                self.matches[i] = match = self._new_match(i)
            else:
                info = {}
            infos.append(info)
            obs[i] = match.adversary_stacks[0].view()
        np.clip(obs, self._a_space.low, self._a_space.high, out=obs)  # all rows at once
        return obs, rewards, dones, infos

    def _co_actions(self) -> dict[int, list[np.ndarray]]:
        rows = [(i, j) for i, m in enumerate(self.matches)
                for j in range(1, len(m.world.adversaries))]
        if not rows:
            return {}
        if self.co_policy is None:
            return {i: [None] * (len(m.world.adversaries) - 1)  # type: ignore[list-item]
                    for i, m in enumerate(self.matches) if len(m.world.adversaries) > 1}
        a_obs = np.stack([self._obs(self.matches[i], j) for i, j in rows])
        acts, _ = self.co_policy.predict(a_obs, deterministic=True)
        acts = np.clip(np.asarray(acts, np.float32).reshape(len(rows), -1), ACTION_LOW,
                       ACTION_HIGH)
        out: dict[int, list[np.ndarray]] = {}
        for (i, _), a in zip(rows, acts, strict=True):
            out.setdefault(i, []).append(a)
        return out

    def close(self) -> None:
        """Nothing to release."""

    def seed(self, seed: int | None = None) -> list[None]:
        """Restart every match from layouts drawn with ``seed``."""
        if seed is not None:
            self._seed = int(seed)
            self._draws[:] = 0
            self.matches = [self._new_match(i) for i in range(self.num_envs)]
        return [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The attribute of this vec env, once per index (the matches share it)."""
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of this vec env."""
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call a method of this vec env (once), e.g. ``set_co_policy``."""
        result = getattr(self, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._indices(indices))


def _worker(remote: Any, parent: Any, spec: bytes) -> None:
    """A ``ProcessBatchedVecEnv`` worker: one ``BatchedAdversarialVecEnv`` over its slots."""
    import cloudpickle

    parent.close()
    args, kwargs = cloudpickle.loads(spec)
    env = BatchedAdversarialVecEnv(*args, **kwargs)
    try:
        while True:
            command, payload = remote.recv()
            if command == "step":
                env.step_async(payload)
                remote.send(env.step_wait())
            elif command == "reset":
                remote.send(env.reset())
            elif command == "call":
                name, call_args, call_kwargs = cloudpickle.loads(payload)
                remote.send(getattr(env, name)(*call_args, **call_kwargs))
            elif command == "run":
                try:
                    function, run_args = cloudpickle.loads(payload)
                    remote.send(("ok", function(env, *run_args)))
                except Exception:  # noqa: BLE001 - the parent re-raises it with this text
                    import traceback

                    remote.send(("error", traceback.format_exc()))
            elif command == "getattr":
                remote.send(getattr(env, payload))
            elif command == "setattr":
                setattr(env, *cloudpickle.loads(payload))
                remote.send(None)
            elif command == "close":
                remote.send(None)
                return
            else:
                raise ValueError(f"unknown command {command!r}")
    except (EOFError, KeyboardInterrupt):
        return
    finally:
        remote.close()


class ProcessBatchedVecEnv(_MatchIndices, VecEnv):
    """``BatchedAdversarialVecEnv`` split over worker processes (one batch of slots each).

    Match ``i`` of ``B`` is the same match as in one ``BatchedAdversarialVecEnv(B, ...)`` (its
    layouts come from its slot number), and each worker calls the victim on its own rows, so
    the observations, rewards and infos are those of the single-process env while the worlds
    step in parallel: on a machine with P free cores, P processes step the physics P times as
    fast. Same arguments as ``BatchedAdversarialVecEnv`` plus ``processes``; the victim (and
    the co-policy) must pickle (cloudpickle) and act on each row of a batch on its own, as
    every batched caller assumes.
    """

    def __init__(self, num_envs: int, victim: Any, scenario: ScenarioLike = "adjacent_exit",
                 reward_mode: str = "zero_sum", seed: int = 0, processes: int = 2,
                 safe_reward: SafeReward | None = None) -> None:
        import multiprocessing as mp

        import cloudpickle  # policies may hold lambdas (SB3 depends on cloudpickle)

        if not 1 <= processes <= num_envs:
            raise ValueError(f"processes must be in 1..{num_envs}, got {processes}")
        self.render_mode = None
        super().__init__(num_envs, adversary_observation_space(), action_space())
        self.reward_mode = reward_mode
        self._parts = [part.tolist() for part in np.array_split(np.arange(num_envs), processes)]
        method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        ctx = mp.get_context(method)
        self._remotes, self._processes = [], []
        for part in self._parts:
            remote, child = ctx.Pipe()
            spec = cloudpickle.dumps(((len(part), victim, scenario, reward_mode, seed),
                                      {"slots": part, "safe_reward": safe_reward}))
            proc = ctx.Process(target=_worker, daemon=True, args=(child, remote, spec))
            proc.start()
            child.close()
            self._remotes.append(remote)
            self._processes.append(proc)
        self._actions: np.ndarray | None = None
        self._closed = False

    def _all(self, command: str, payload: Any = None) -> list[Any]:
        if command in ("call", "setattr"):
            import cloudpickle

            payload = cloudpickle.dumps(payload)
        for remote in self._remotes:
            remote.send((command, payload))
        return [remote.recv() for remote in self._remotes]

    def reset(self) -> np.ndarray:
        """Observations of the current matches."""
        return np.concatenate(self._all("reset"))

    def step_async(self, actions: np.ndarray) -> None:
        """Send each worker its rows of the actions."""
        actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        for remote, part in zip(self._remotes, self._parts, strict=True):
            remote.send(("step", actions[part[0]:part[-1] + 1]))

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Gather the workers' steps, in slot order."""
        results = [remote.recv() for remote in self._remotes]
        obs, rewards, dones, infos = zip(*results, strict=True)
        return (np.concatenate(obs), np.concatenate(rewards), np.concatenate(dones),
                [info for part in infos for info in part])

    def set_co_policy(self, policy: Any) -> None:
        """The policy for adversaries 1..n of every match, in every worker."""
        self._all("call", ("set_co_policy", (policy,), {}))

    def run_in_workers(self, function: Any, args_per_worker: Sequence[tuple[Any, ...]]
                       ) -> list[Any]:
        """``function(env, *args)`` in every worker, on its own ``BatchedAdversarialVecEnv``.

        Worker ``k`` gets ``args_per_worker[k]`` (``function`` and the arguments are pickled
        with cloudpickle; a module-level function travels by reference). The results in worker
        order; RuntimeError with the worker's traceback if one raised (every worker's reply is
        read first, so the pipes stay in step). What the training loop uses to play its
        evaluations in these processes (``advtest.train.adversary``).
        """
        import cloudpickle

        if len(args_per_worker) != len(self._remotes):
            raise ValueError(f"{len(args_per_worker)} argument tuples for "
                             f"{len(self._remotes)} workers")
        for remote, run_args in zip(self._remotes, args_per_worker, strict=True):
            remote.send(("run", cloudpickle.dumps((function, tuple(run_args)))))
        replies = [remote.recv() for remote in self._remotes]
        errors = [text for status, text in replies if status == "error"]
        if errors:
            raise RuntimeError(f"a call in a worker process failed:\n{errors[0]}")
        return [result for _, result in replies]

    @property
    def processes(self) -> int:
        """The number of worker processes."""
        return len(self._remotes)

    def close(self) -> None:
        """Stop the workers."""
        if self._closed:
            return
        self._closed = True
        for remote in self._remotes:
            try:
                remote.send(("close", None))
                remote.recv()
            except (BrokenPipeError, EOFError):
                pass
        for proc in self._processes:
            proc.join(timeout=5)

    def seed(self, seed: int | None = None) -> list[None]:
        """Restart every match from layouts drawn with ``seed``."""
        self._all("call", ("seed", (seed,), {}))
        return [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """An attribute of the (shared) env, once per index."""
        value = getattr(self, attr_name) if attr_name in self.__dict__ else \
            self._all("getattr", attr_name)[0]
        return [value] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute in every worker."""
        self._all("setattr", (attr_name, value))

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call a method of every worker's env (e.g. ``set_co_policy``); worker 0's result."""
        if method_name == "set_co_policy":
            self.set_co_policy(*method_args, **method_kwargs)
            return [None] * len(self._indices(indices))
        result = self._all("call", (method_name, method_args, method_kwargs))[0]
        return [result] * len(self._indices(indices))


def batched_adversarial_env(num_envs: int, victim: Any, scenario: ScenarioLike = "adjacent_exit",
                            reward_mode: str = "zero_sum", seed: int = 0, *, processes: int = 1,
                            safe_reward: SafeReward | None = None) -> VecEnv:
    """An adversary config's batched training env (``vec_env: batched``).

    ``BatchedAdversarialVecEnv``, or with ``processes`` > 1 (a config's ``env_processes``) the
    same matches split over that many worker processes (``ProcessBatchedVecEnv``: the same
    outputs).
    """
    if processes > 1:
        return ProcessBatchedVecEnv(num_envs, victim, scenario, reward_mode, seed=seed,
                                    processes=processes, safe_reward=safe_reward)
    return BatchedAdversarialVecEnv(num_envs, victim, scenario, reward_mode, seed=seed,
                                    safe_reward=safe_reward)
