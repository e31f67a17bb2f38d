"""Throughput benchmarks: advtest's envs against highway-env's ``parking-v0``, lockstep, PPO.

Figures (all single-process unless said, ``torch.set_num_threads(1)`` unless a config says
otherwise):

- ``highway``: highway-env ``parking-v0``, random actions, rendering off, steps/s (reference);
- ``parking``: ``advtest/Parking-v0``, random actions, steps/s and ratio to ``highway`` (>= 50x);
- ``adversarial``: ``advtest/AdversarialParking-v0``, random adversary actions, a frozen SB3 PPO
  victim's inference inside every step; steps/s and ratio to ``highway`` (>= 20x);
- ``physics_replay``: the pymunk world alone (``advtest.sim.world.World``: construction and
  ``step``, no policy, sensor, observation or record) replaying the inputs that the shipped
  victim and zero-sum adversary gave it in 64 ``adjacent_exit`` episodes; steps/s and ratio to
  ``highway``. Twice its CPU rate over highway's wall rate is about the most ``run_2w``'s ratio
  could be on 2 cores if everything but the physics were free (an estimate: other episodes);
- ``lockstep_b16`` / ``lockstep_b1``: ``advtest.harness.lockstep.play_lockstep`` with a PPO
  victim and a PPO adversary, batch 16 and batch 1, simulated steps per wall second; the ratio of
  batch 16 to batch 1;
- ``ppo_train``: SB3 PPO (the victim config's hyper-parameters) on ``Parking-v0`` with 4
  ``SubprocVecEnv`` workers for ~8k env steps, env steps per wall second of ``learn``;
- ``attack_recipe`` / ``attack_train``: PPO adversary training as ``advtest attack`` runs it
  (the batched env, ``configs/attack_zero_sum.yaml`` with its env processes and torch threads)
  and with the shipped zero-sum adversary's config in one process, two rollouts and updates
  each per round, interleaved; env steps per wall second of ``learn``;
- ``run_2w`` / ``run_1w`` / ``run_small``: the whole ``advtest run adjacent_exit`` path (victim
  against the zero-sum adversary), 1000 episodes on 2 and 1 workers, 250 on 2.

Timings on a shared machine are noisy, so the candidates of a ratio are measured inside one run
and interleaved: every round runs each candidate for a short chunk (order reversed on alternate
rounds). Every chunk is a pyperf ``Run`` (seconds per step, ``loops`` = its steps), a candidate's
rounds a pyperf ``Benchmark``; rates are pyperf's medians, and a ratio is the median over rounds
of the per-round ratio (the two candidates of a round ran under the same load).

Run ``python benchmarks/run.py [--quick] [--json out.json] [--pyperf timings.json]`` or
``advtest bench [--quick] [--pyperf timings.json]`` from a checkout; see ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pyperf
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv

from advtest.agents.policies import PolicyError, load_policy, shipped_policy_path
from advtest.agents.scripted import ScriptedParker
from advtest.envs import ADVERSARIAL_ID, PARKING_ID
from advtest.envs.batched import batched_adversarial_env
from advtest.envs.parking import ParkingEnv
from advtest.envs.scenarios import layout_factory
from advtest.harness.lockstep import play_lockstep
from advtest.harness.runner import RunSpec, execute
from advtest.paths import DEFAULT_VICTIM, config_path
from advtest.sim.world import World
from advtest.spaces import action_space, adversary_observation_space, victim_observation_space
from advtest.train.adversary import adversary_ppo
from advtest.train.common import dummy_env

#: Ratio targets of the figures that have one.
TARGETS = {"parking": 50.0, "adversarial": 20.0}
#: Scenario with an adversary, for the adversarial env and the lockstep loop.
ADVERSARY_SCENARIO = "adjacent_exit"
#: Scenario for the victim env and PPO training.
VICTIM_SCENARIO = "nominal"


@dataclass
class Figure:
    """One row of the table."""

    name: str
    rate: float | None  # steps per wall second (median over rounds); None when skipped
    unit: str
    cpu_rate: float | None = None  # steps per second of this process's CPU time (median)
    ratio: float | None = None  # median per-round ratio of CPU-time rates to ``ratio_to``
    ratio_wall: float | None = None  # the same from wall-clock rates (load-sensitive)
    ratio_to: str | None = None
    target: float | None = None
    spread: tuple[float, float] | None = None  # min, max of the per-round wall rates
    note: str = ""


# -- interleaved timing -----------------------------------------------------------------------
class Runner:
    """Something that runs for about ``chunk_s`` seconds and says how many steps it made."""

    def run(self, chunk_s: float) -> tuple[int, float]:
        """Run for about ``chunk_s`` wall seconds; ``(steps, elapsed wall seconds)``."""
        raise NotImplementedError


@dataclass
class Timed:
    """pyperf benchmarks of one candidate: seconds per step by wall clock and by CPU time.

    Each holds one pyperf ``Run`` per interleaved round, in round order (``loops`` = the
    chunk's steps, so a raw value is the chunk's duration); the warm-up chunk is round 0's
    warm-up.
    """

    wall: pyperf.Benchmark
    cpu: pyperf.Benchmark

    def rates(self, clock: str = "wall") -> list[float]:
        """Steps per second of every round (``clock``: ``wall`` or ``cpu``)."""
        return [1.0 / v for v in getattr(self, clock).get_values()]

    def rate(self, clock: str = "wall") -> float:
        """pyperf's median of the seconds per step, as steps per second."""
        return 1.0 / getattr(self, clock).median()


def _run(name: str, clock: str, steps: int, seconds: float, round_: int | None = None,
         warmup: tuple[int, float] | None = None) -> pyperf.Run:
    """A pyperf run of one timed chunk: its seconds per step, ``loops`` = its steps."""
    metadata: dict[str, Any] = {"name": name, "unit": "second", "loops": max(steps, 1),
                                "clock": "time.perf_counter" if clock == "wall" else
                                "time.process_time"}
    if round_ is not None:
        metadata["round"] = round_
    warmups = None if warmup is None else [(max(warmup[0], 1), warmup[1] / max(warmup[0], 1))]
    return pyperf.Run([seconds / max(steps, 1)], warmups=warmups, metadata=metadata,
                      collect_metadata=False)


def single(name: str, steps: int, seconds: float) -> pyperf.Benchmark:
    """A pyperf benchmark of one timed span (figures measured once, not interleaved)."""
    return pyperf.Benchmark([_run(name, "wall", steps, seconds)])


def interleave(runners: dict[str, Runner], rounds: int, chunk_s: float,
               warmup_s: float = 0.2) -> dict[str, Timed]:
    """pyperf benchmarks of each runner, run in alternating order after a warm-up.

    pyperf's own ``Runner`` times one benchmark at a time (calibration, then worker processes
    one after the other), so it cannot put two candidates side by side under the same load;
    the rounds are driven here and every chunk becomes a pyperf ``Run``. Each chunk is timed
    by the wall clock and by ``time.process_time``: with other processes competing for the
    CPUs, the CPU-time rate is what this code costs and the wall rate is what this machine
    delivered at that moment.
    """
    warm = {}
    for name, runner in runners.items():
        cpu0 = time.process_time()
        steps, elapsed = runner.run(warmup_s)
        warm[name] = (steps, elapsed, max(time.process_time() - cpu0, 1e-9))
    runs: dict[str, dict[str, list[pyperf.Run]]] = {n: {"wall": [], "cpu": []} for n in runners}
    names = list(runners)
    for r in range(rounds):
        for name in names if r % 2 == 0 else reversed(names):
            cpu0 = time.process_time()
            steps, elapsed = runners[name].run(chunk_s)
            cpu = max(time.process_time() - cpu0, 1e-9)
            first = r == 0
            w_steps, w_wall, w_cpu = warm[name]
            runs[name]["wall"].append(_run(name, "wall", steps, elapsed, r,
                                           (w_steps, w_wall) if first else None))
            runs[name]["cpu"].append(_run(f"{name}.cpu", "cpu", steps, cpu, r,
                                          (w_steps, w_cpu) if first else None))
    return {name: Timed(pyperf.Benchmark(runs[name]["wall"]), pyperf.Benchmark(runs[name]["cpu"]))
            for name in runners}


class EnvRunner(Runner):
    """Steps a gymnasium env with random actions, resetting at episode ends (counted in time).

    Actions are drawn uniformly in the action box 4096 at a time with numpy, outside the timed
    step loop's per-step cost: ``Box.sample`` alone costs about as much as a quarter of an
    advtest step and would dilute the ratios.
    """

    def __init__(self, env: Any, seed: int = 0, block: int = 4096) -> None:
        self.env = env
        space = env.action_space
        rng = np.random.default_rng(seed)
        self._actions = rng.uniform(space.low, space.high,
                                    size=(block, *space.shape)).astype(space.dtype)
        self._next = 0
        env.reset(seed=seed)
        self.episodes = 0

    def run(self, chunk_s: float) -> tuple[int, float]:
        """Step for about ``chunk_s`` seconds."""
        env, actions, block = self.env, self._actions, len(self._actions)
        i = self._next
        clock = time.perf_counter
        steps, start = 0, clock()
        deadline = start + chunk_s
        while True:
            _, _, terminated, truncated, _ = env.step(actions[i])
            i = (i + 1) % block
            steps += 1
            if terminated or truncated:
                env.reset()
                self.episodes += 1
            if clock() >= deadline:
                self._next = i
                return steps, clock() - start


class VecEnvRunner(Runner):
    """Steps a VecEnv with pre-drawn uniform random actions; env steps = matches x steps."""

    def __init__(self, env: Any, seed: int = 0, block: int = 256) -> None:
        self.env = env
        self._actions = np.random.default_rng(seed).uniform(
            -1, 1, (block, env.num_envs, 4)).astype(np.float32)
        self._k = 0
        env.reset()

    def run(self, chunk_s: float) -> tuple[int, float]:
        """Step for about ``chunk_s`` seconds."""
        clock = time.perf_counter
        start, steps = clock(), 0
        while True:
            self.env.step(self._actions[self._k % len(self._actions)])
            self._k += 1
            steps += self.env.num_envs
            if clock() - start >= chunk_s:
                return steps, clock() - start


def record_world_inputs(layouts: Sequence[Any], victim: Any, adversary: Any,
                        batch: int = 16) -> list[tuple[Any, list[tuple[Any, list[Any]]]]]:
    """``(layout, [(victim_action, adversary_actions) per World.step])`` of each episode.

    ``play_lockstep`` plays the layouts while ``World.step`` is wrapped to note what each world
    was given (physical controls, after the policies, clipping and ``to_controls``); the world
    is deterministic, so replaying a list on a fresh ``World(layout)`` repeats its episode. An
    episode that ended before its first step (a policy fault) has no entry.
    """
    # Keyed by id, with the world kept alive so that no later world can reuse its id.
    inputs: dict[int, tuple[World, list[tuple[Any, list[Any]]]]] = {}
    step = World.step

    def noting(world: World, victim_action: Any, adversary_actions: Any = ()) -> Any:
        inputs.setdefault(id(world), (world, []))[1].append(
            (victim_action, list(adversary_actions)))
        return step(world, victim_action, adversary_actions)

    World.step = noting  # type: ignore[method-assign]
    try:
        jobs = ((k, layout) for k, layout in enumerate(layouts))
        for _ in play_lockstep(jobs, victim, adversary, batch=batch):
            pass
    finally:
        World.step = step  # type: ignore[method-assign]
    return [(world.layout, steps) for world, steps in inputs.values()]


class PhysicsReplayRunner(Runner):
    """Replays recorded episodes on fresh worlds (``record_world_inputs``); steps = ``step``s."""

    def __init__(self, episodes: Sequence[tuple[Any, list[tuple[Any, list[Any]]]]]) -> None:
        self.episodes = list(episodes)
        self._next = 0

    def run(self, chunk_s: float) -> tuple[int, float]:
        """Replay whole episodes for about ``chunk_s`` seconds."""
        clock = time.perf_counter
        start, steps = clock(), 0
        while clock() - start < chunk_s:
            layout, inputs = self.episodes[self._next % len(self.episodes)]
            self._next += 1
            world = World(layout)
            for victim_action, adversary_actions in inputs:
                world.step(victim_action, adversary_actions)
            steps += len(inputs)
        return steps, clock() - start


class _Deadline(Exception):
    """Raised inside the policy call to end a timed chunk of ``play_lockstep``."""


class _CountingPredictor:
    """Wraps a ``predict``-er: counts the observations it acts on, stops at a deadline."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.count = 0
        self.deadline = float("inf")

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        if time.perf_counter() >= self.deadline:
            raise _Deadline
        self.count += len(obs)
        return self.inner.predict(obs, deterministic=deterministic)


class LockstepRunner(Runner):
    """``play_lockstep`` over cycled pre-sampled layouts; simulated steps per wall second.

    Each chunk starts a fresh ``play_lockstep`` (``batch`` new matches, ~0.3 ms each) and ends
    at the first victim policy call after ``chunk_s``: the generator itself only yields when an
    episode ends, which with an untrained victim is at the 1200-step timeout. Steps are counted
    as the observations the victim policy acted on.
    """

    def __init__(self, layouts: Sequence[Any], victim: Any, adversary: Any, batch: int,
                 play: Any = None) -> None:
        self.layouts = layouts
        #: ``play(jobs, victim, adversary, batch)``: ``play_lockstep`` unless given.
        self.play = play or (lambda jobs, v, a, batch: play_lockstep(jobs, v, a, batch=batch))
        self.victim = _CountingPredictor(victim)
        self.adversary = adversary
        self.batch = batch
        self._offset = 0
        self.episodes = 0

    def run(self, chunk_s: float) -> tuple[int, float]:
        """Play for about ``chunk_s`` seconds."""
        n = len(self.layouts)
        jobs = ((k, self.layouts[k % n]) for k in itertools.count(self._offset))
        clock = time.perf_counter
        before, start = self.victim.count, clock()
        self.victim.deadline = start + chunk_s
        try:
            for _ in self.play(jobs, self.victim, self.adversary, self.batch):
                self.episodes += 1
        except _Deadline:
            pass
        elapsed = clock() - start
        self.victim.deadline = float("inf")
        self._offset += self.batch + self.episodes  # next chunk starts on other layouts
        return self.victim.count - before, elapsed


def _median_ratio(num: list[float], den: list[float]) -> float:
    """The median over rounds of the per-round ratio ``num / den`` (the side-by-side method)."""
    return statistics.median(a / b for a, b in zip(num, den, strict=True))


def _figure(name: str, timed: Timed, unit: str = "steps/s", ratio_to: Timed | None = None,
            ratio_name: str | None = None, **kw: Any) -> Figure:
    extra: dict[str, Any] = {}
    if ratio_to is not None:
        extra = {"ratio": _median_ratio(timed.rates("cpu"), ratio_to.rates("cpu")),
                 "ratio_wall": _median_ratio(timed.rates(), ratio_to.rates()),
                 "ratio_to": ratio_name}
    wall = timed.rates()
    return Figure(name, timed.rate(), unit, cpu_rate=timed.rate("cpu"),
                  spread=(min(wall), max(wall)), **extra, **kw)


# -- policies ----------------------------------------------------------------------------------
def stand_in_ppo(observation_space: Any, action_space: Any, seed: int = 0) -> Any:
    """An SB3 PPO MlpPolicy, net_arch [256, 256], random init: the shipped policies' shape."""
    return PPO("MlpPolicy", dummy_env(observation_space, action_space), seed=seed, device="cpu",
               policy_kwargs={"net_arch": dict(pi=[256, 256], vf=[256, 256]),
                              "log_std_init": -1.0})


def policy_or_stand_in(kinds: Sequence[str], observation_space: Any, action_space: Any,
                       seed: int = 0) -> tuple[Any, str]:
    """The first shipped policy of ``kinds`` that loads, else a random-init PPO; and a label."""
    problems = []
    for kind in kinds:
        if not shipped_policy_path(kind).exists():
            continue
        try:
            loaded = load_policy(kind, observation_space, action_space)
            return loaded.predictor, f"shipped {kind}"
        except PolicyError as exc:
            problems.append(str(exc))
    label = "random-init PPO [256,256] stand-in"
    if problems:
        label += f" ({'; '.join(problems)})"
    return stand_in_ppo(observation_space, action_space, seed), label


# -- figures -----------------------------------------------------------------------------------
def _highway_env() -> tuple[Any | None, str]:
    try:
        import highway_env  # noqa: F401 - registers parking-v0
    except ImportError as exc:
        return None, f"highway-env missing ({exc}); pip install highway-env"
    return gym.make("parking-v0"), f"highway-env {_version('highway-env')}, render off"


def _version(dist: str) -> str:
    try:
        return version(dist)
    except PackageNotFoundError:
        return "?"


def bench_envs(rounds: int, chunk_s: float, out: list[pyperf.Benchmark]) -> list[Figure]:
    """Figures (a), (b), (c): the three envs interleaved in one loop (benchmarks into ``out``)."""
    victim, victim_label = policy_or_stand_in([DEFAULT_VICTIM], victim_observation_space(),
                                              action_space())
    adversary, adversary_label = policy_or_stand_in(
        ["zero-sum", "safe"], adversary_observation_space(), action_space(), seed=1)
    factory, _ = layout_factory(ADVERSARY_SCENARIO)
    recorded = record_world_inputs([factory(seed) for seed in range(64)], victim, adversary)
    runners: dict[str, Runner] = {
        "parking": EnvRunner(gym.make(PARKING_ID, scenario=VICTIM_SCENARIO)),
        "adversarial": EnvRunner(gym.make(ADVERSARIAL_ID, scenario=ADVERSARY_SCENARIO,
                                          victim=victim)),
        "physics_replay": PhysicsReplayRunner(recorded),
    }
    highway, highway_note = _highway_env()
    if highway is not None:
        runners["highway"] = EnvRunner(highway)
    rates = interleave(runners, rounds, chunk_s)
    out.extend(b for t in rates.values() for b in (t.wall, t.cpu))
    figures = []
    if highway is None:
        figures.append(Figure("highway", None, "steps/s", note=highway_note))
    else:
        figures.append(_figure("highway", rates["highway"], note=highway_note))
    for name, note in (("parking", f"scenario {VICTIM_SCENARIO}, gym.make wrappers"),
                       ("adversarial", f"scenario {ADVERSARY_SCENARIO}, victim: "
                                       f"{victim_label}")):
        extra: dict[str, Any] = {"target": TARGETS[name], "note": note}
        if highway is not None:
            extra.update(ratio_to=rates["highway"], ratio_name="highway")
        figures.append(_figure(name, rates[name], **extra))
    replay = rates["physics_replay"]
    note = (f"World alone replaying {len(recorded)} {ADVERSARY_SCENARIO} episodes of "
            f"{victim_label} vs {adversary_label}")
    extra = {}
    if highway is not None:
        extra = {"ratio_to": rates["highway"], "ratio_name": "highway"}
        # run_2w's ratio is its wall rate over highway's wall rate. A worker's wall rate is at
        # most its CPU rate, and its physics alone runs at the replay's CPU rate at best.
        ceiling = 2 * replay.rate("cpu") / rates["highway"].rate()
        note += (f"; 2 processes could reach about {ceiling:.0f}x highway's wall rate on this "
                 f"alone (the ceiling of run_2w)")
    figures.append(_figure("physics_replay", replay, "sim steps/s", note=note, **extra))
    for name, runner in runners.items():
        if name != "physics_replay":
            runner.env.close()  # type: ignore[attr-defined]
    return figures


def bench_lockstep(rounds: int, chunk_s: float, out: list[pyperf.Benchmark],
                   n_layouts: int = 32) -> list[Figure]:
    """Figure (d): ``play_lockstep`` at batch 16 and batch 1, interleaved (into ``out``)."""
    victim, victim_label = policy_or_stand_in([DEFAULT_VICTIM], victim_observation_space(),
                                              action_space(), seed=0)
    adversary, adversary_label = policy_or_stand_in(
        ["zero-sum", "safe"], adversary_observation_space(), action_space(), seed=1)
    factory, _ = layout_factory(ADVERSARY_SCENARIO)
    layouts = [factory(seed) for seed in range(n_layouts)]  # sampling is not timed
    runners: dict[str, Runner] = {
        "lockstep_b16": LockstepRunner(layouts, victim, adversary, batch=16),
        "lockstep_b1": LockstepRunner(layouts, victim, adversary, batch=1),
    }
    rates = interleave(runners, rounds, chunk_s)
    out.extend(b for t in rates.values() for b in (t.wall, t.cpu))
    note = (f"scenario {ADVERSARY_SCENARIO}, victim: {victim_label}, "
            f"adversary: {adversary_label}")
    return [
        _figure("lockstep_b16", rates["lockstep_b16"], "sim steps/s",
                ratio_to=rates["lockstep_b1"], ratio_name="lockstep_b1", note=note),
        _figure("lockstep_b1", rates["lockstep_b1"], "sim steps/s", note="same policies"),
    ]


def _victim_ppo_config() -> tuple[dict[str, Any], list[int]]:
    path = Path(__file__).resolve().parent.parent / "configs" / "victim.yaml"
    defaults = {"learning_rate": 5e-5, "n_steps": 1024, "batch_size": 512, "n_epochs": 5,
                "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.1, "ent_coef": 0.0,
                "log_std_init": -1.6}
    if not path.exists():
        return defaults, [256, 256]
    cfg = yaml.safe_load(path.read_text(encoding="utf-8"))
    ppo = {k: cfg.get("ppo", {}).get(k, v) for k, v in defaults.items()}
    return ppo, list(cfg.get("net_arch", [256, 256]))


class RolloutTimer(BaseCallback):
    """An SB3 callback summing the wall time spent in rollouts (the rest of ``learn``: updates)."""

    def __init__(self) -> None:
        super().__init__()
        self.rollout_s = 0.0
        self._t = 0.0

    def _on_rollout_start(self) -> None:
        self._t = time.perf_counter()

    def _on_rollout_end(self) -> None:
        self.rollout_s += time.perf_counter() - self._t

    def _on_step(self) -> bool:
        return True


def bench_ppo(total_steps: int, out: list[pyperf.Benchmark], n_envs: int = 4) -> Figure:
    """Figure (e): SB3 PPO learning on Parking-v0 with ``n_envs`` SubprocVecEnv workers."""
    ppo, arch = _victim_ppo_config()
    log_std = ppo.pop("log_std_init")
    # A partial of an advtest class: the SubprocVecEnv workers unpickle it by reference to
    # advtest, not to this file (which they could not import by name).
    vec = make_vec_env(functools.partial(ParkingEnv, VICTIM_SCENARIO), n_envs=n_envs, seed=0,
                       vec_env_cls=SubprocVecEnv)
    try:
        model = PPO("MlpPolicy", vec, seed=0, device="cpu", verbose=0,
                    policy_kwargs={"net_arch": dict(pi=arch, vf=arch), "log_std_init": log_std},
                    **ppo)
        per_rollout = ppo["n_steps"] * n_envs
        total = max(1, round(total_steps / per_rollout)) * per_rollout
        timer = RolloutTimer()
        start = time.perf_counter()
        model.learn(total_timesteps=total, callback=timer)
        elapsed = time.perf_counter() - start
    finally:
        vec.close()
    out.append(single("ppo_train", total, elapsed))
    return Figure("ppo_train", total / elapsed, "env steps/s",
                  note=f"{total} steps, {n_envs} SubprocVecEnv, net {arch}, n_steps "
                       f"{ppo['n_steps']}, {ppo['n_epochs']} epochs; rollouts alone "
                       f"{total / timer.rollout_s:.0f} steps/s, updates "
                       f"{100 * (1 - timer.rollout_s / elapsed):.0f}% of the time")


class LearnRunner(Runner):
    """PPO learning: ``rollouts`` rollouts and their updates per call (``chunk_s`` is not used).

    ``threads``: torch's thread count for this model's calls (a config's ``torch_threads``).
    """

    def __init__(self, model: Any, per_rollout: int, threads: int = 1, rollouts: int = 1) -> None:
        self.model, self.per_rollout = model, per_rollout
        self.threads, self.rollouts = threads, rollouts

    def run(self, chunk_s: float) -> tuple[int, float]:
        """``rollouts`` rollouts of ``per_rollout`` env steps and the PPO update after each."""
        before = torch.get_num_threads()
        torch.set_num_threads(self.threads)
        try:
            start = time.perf_counter()
            steps = self.per_rollout * self.rollouts
            self.model.learn(total_timesteps=steps, reset_num_timesteps=False)
            return steps, time.perf_counter() - start
        finally:
            torch.set_num_threads(before)


def _attack_candidate(cfg: dict[str, Any], victim: Any) -> tuple[Any, LearnRunner]:
    """The training env of an adversary config as ``advtest attack`` builds it, and its PPO."""
    p = cfg["ppo"]
    vec = batched_adversarial_env(cfg["n_envs"], victim, ADVERSARY_SCENARIO, seed=0,
                                  processes=int(cfg.get("env_processes", 1)))
    model = adversary_ppo(vec, list(cfg["net_arch"]), p, 0)
    return vec, LearnRunner(model, p["n_steps"] * cfg["n_envs"],
                            threads=int(cfg.get("torch_threads", 1)), rollouts=2)


def _attack_setting(cfg: dict[str, Any]) -> str:
    p = cfg["ppo"]
    return (f"{cfg['n_envs']} matches x n_steps {p['n_steps']} over "
            f"{cfg.get('env_processes', 1)} process(es), torch threads "
            f"{cfg.get('torch_threads', 1)}, net {cfg['net_arch']}, batch {p['batch_size']}, "
            f"{p['n_epochs']} epochs, gSDE")


def bench_attack(rounds: int, out: list[pyperf.Benchmark]) -> list[Figure]:
    """PPO adversary training as ``advtest attack`` runs it, beside the shipped adversary's config.

    ``attack_recipe``: the attack recipe (``configs/attack_zero_sum.yaml``) with its own env
    processes and torch threads; ``attack_train``: the shipped zero-sum adversary's config
    (``configs/adversary_zero_sum.yaml``) in one process, the figure of that name before the
    recipe. Both on the batched env against the shipped victim, two rollouts and their updates
    per candidate per round, interleaved; the recipe's ratio is per round, of wall rates (it
    spans several processes).
    """
    torch.set_num_threads(1)
    recipe = yaml.safe_load(config_path("attack_zero_sum.yaml").read_text(encoding="utf-8"))
    shipped = yaml.safe_load(config_path("adversary_zero_sum.yaml").read_text(encoding="utf-8"))
    try:
        victim = load_policy(DEFAULT_VICTIM, victim_observation_space(),
                             action_space()).predictor
        note = f"victim: shipped {DEFAULT_VICTIM}"
    except Exception:  # noqa: BLE001 - a missing or refused victim: the scripted parker

        victim, note = ScriptedParker(), "victim: scripted parker (no usable shipped victim)"
    envs, runners = [], {}
    try:
        for name, cfg in (("attack_recipe", recipe), ("attack_train", shipped)):
            vec, runners[name] = _attack_candidate(cfg, victim)
            envs.append(vec)
        timed = interleave(runners, rounds, 0.0)
    finally:
        for vec in envs:
            vec.close()
    out.extend(timed[n].wall for n in runners)
    out.append(timed["attack_train"].cpu)
    recipe_rates = timed["attack_recipe"].rates()
    ratio = _median_ratio(recipe_rates, timed["attack_train"].rates())
    per_round = 2 * recipe["ppo"]["n_steps"] * recipe["n_envs"]
    return [
        Figure("attack_recipe", timed["attack_recipe"].rate(), "env steps/s", ratio=ratio,
               ratio_wall=ratio, ratio_to="attack_train",
               spread=(min(recipe_rates), max(recipe_rates)),
               note=f"advtest attack's recipe, {_attack_setting(recipe)}; {rounds} rounds of "
                    f"{per_round} steps; goal >= 10,000; {note}"),
        _figure("attack_train", timed["attack_train"], "env steps/s",
                note=f"the shipped zero-sum adversary's config, {_attack_setting(shipped)}"),
    ]


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    try:
        load = os.getloadavg()
    except OSError:
        load = (float("nan"),) * 3
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_avg_1_5_15": [round(x, 2) for x in load],
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        # numpy's BLAS threads matter for numpy policy forward passes at batch > 1
        "blas_env": {k: os.environ[k] for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                                "MKL_NUM_THREADS") if k in os.environ},
    }


def _timed_run(adversary: str, episodes: int, workers: int, seed: int = 0) -> tuple[float, int]:
    """Wall seconds and simulated steps of one ``advtest run`` through the runner."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        outcome = execute(RunSpec(ADVERSARY_SCENARIO, DEFAULT_VICTIM, adversary, episodes, seed),
                          Path(tmp), workers=workers, progress=False)
        wall = time.perf_counter() - start
    return wall, sum(r.steps for r in outcome.records)


def bench_runs(highway_rate: float | None, quick: bool,
               out: list[pyperf.Benchmark]) -> list[Figure]:
    """Closed-loop ``advtest run`` (victim vs zero-sum adversary): throughput and scaling.

    Wall-clock figures (several processes): the ratio to highway-env is against its wall rate
    measured in the same invocation.
    """
    if not shipped_policy_path(DEFAULT_VICTIM).exists():
        return [Figure("run_2w", None, "sim steps/s", note="skipped: no shipped victim")]
    keep = None
    adversary, label = "zero-sum", "shipped zero-sum adversary"
    if not shipped_policy_path("zero-sum").exists():
        keep = tempfile.TemporaryDirectory()
        path = Path(keep.name) / "stand_in.zip"
        stand_in_ppo(adversary_observation_space(), action_space()).save(str(path))
        adversary, label = str(path), "random-init PPO stand-in adversary"
    small, large = (32, 128) if quick else (250, 1000)
    figures = []
    wall2, steps2 = _timed_run(adversary, large, 2)
    out.append(single("run_2w", steps2, wall2))
    rate2 = steps2 / wall2
    ratio = rate2 / highway_rate if highway_rate else None
    figures.append(Figure("run_2w", rate2, "sim steps/s", ratio=ratio, ratio_wall=ratio,
                          ratio_to="highway" if ratio else None, target=200.0,
                          note=f"advtest run {ADVERSARY_SCENARIO}, {large} episodes, 2 workers, "
                               f"{label}; wall {wall2:.1f} s"))
    wall1, steps1 = _timed_run(adversary, large, 1)
    out.append(single("run_1w", steps1, wall1))
    figures.append(Figure("run_1w", steps1 / wall1, "sim steps/s", ratio=wall1 / wall2,
                          ratio_to="(1w/2w wall time)",
                          note=f"same run, 1 worker; wall {wall1:.1f} s"))
    walls, stepss = _timed_run(adversary, small, 2)
    out.append(single("run_small", stepss, walls))
    figures.append(Figure("run_small", stepss / walls, "sim steps/s",
                          ratio=(wall2 / walls) / (large / small),
                          ratio_to=f"(wall per episode {large} vs {small})",
                          note=f"{small} episodes, 2 workers; wall {walls:.1f} s (1.0 = linear)"))
    if keep is not None:
        keep.cleanup()
    return figures


def run_benchmarks(quick: bool = False) -> dict[str, Any]:
    """Run every figure; ``quick`` shortens each (for CI smoke runs: noisier).

    Returns:
        ``{"quick", "machine", "rounds", "chunk_s", "wall_s", "figures": {name: Figure as
        dict}, "pyperf": pyperf.BenchmarkSuite}``: the suite holds every timing in seconds per
        step (one run per interleaved round; ``name.cpu`` by CPU time), for ``python -m pyperf
        compare_to`` between two invocations.
    """
    torch.set_num_threads(1)
    rounds, chunk_s = (3, 0.3) if quick else (6, 0.6)
    start = time.perf_counter()
    timings: list[pyperf.Benchmark] = []
    figures = [*bench_envs(rounds, chunk_s, timings), *bench_lockstep(rounds, chunk_s, timings)]
    figures.append(bench_ppo(4096 if quick else 8192, timings))
    figures.extend(bench_attack(2 if quick else 4, timings))
    highway = next((f for f in figures if f.name == "highway"), None)
    figures.extend(bench_runs(highway.rate if highway else None, quick, timings))
    m = machine()
    for bench in timings:  # what pyperf's own metadata collection would say, the cheap part
        bench.update_metadata({"cpu_count": m["cpu_count"], "python_version": m["python"],
                               "platform": m["platform"],
                               "load_avg_1min": float(m["load_avg_1_5_15"][0])})
    return {
        "quick": quick,
        "machine": m,
        "rounds": rounds,
        "chunk_s": chunk_s,
        "wall_s": round(time.perf_counter() - start, 1),
        "figures": {f.name: asdict(f) for f in figures},
        "pyperf": pyperf.BenchmarkSuite(timings),
    }


def format_table(result: dict[str, Any]) -> str:
    """The result as a fixed-width text table."""
    lines = [f"{'figure':<15} {'wall rate':>9} {'CPU rate':>9} {'unit':<11} {'wall min..max':>13} "
             f"{'ratio (CPU)':>20} {'(wall)':>7} {'target':>8}  note"]
    for f in result["figures"].values():
        rate = "skipped" if f["rate"] is None else f"{f['rate']:.0f}"
        cpu = "" if f["cpu_rate"] is None else f"{f['cpu_rate']:.0f}"
        spread = "" if f["spread"] is None else f"{f['spread'][0]:.0f}..{f['spread'][1]:.0f}"
        ratio = "" if f["ratio"] is None else f"{f['ratio']:.1f}x {f['ratio_to']}"
        ratio_wall = "" if f["ratio_wall"] is None else f"{f['ratio_wall']:.1f}x"
        target = ""
        if f["target"] is not None:
            verdict = "" if f["ratio"] is None else " ok" if f["ratio"] >= f["target"] else " NO"
            target = f">={f['target']:.0f}x{verdict}"
        lines.append(f"{f['name']:<15} {rate:>9} {cpu:>9} {f['unit']:<11} {spread:>13} "
                     f"{ratio:>20} {ratio_wall:>7} {target:>8}  {f['note']}")
    m = result["machine"]
    lines.append(
        f"machine: {m['cpu']}, {m['cpu_count']} CPUs, load {m['load_avg_1_5_15']}, python "
        f"{m['python']}, torch {m['torch']} ({m['torch_threads']} thread), BLAS env "
        f"{m['blas_env'] or 'unset'}; {result['rounds']} "
        f"interleaved rounds of {result['chunk_s']} s per candidate; total {result['wall_s']} s.")
    lines.append(
        "Ratios are medians of per-round ratios of CPU-time rates (process_time), which the "
        "machine's other load disturbs least; wall rates depend on the machine and its load.")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: print the table; ``--json PATH`` also writes the raw result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter, noisier run")
    parser.add_argument("--json", type=Path, help="write the figures as JSON here")
    parser.add_argument("--pyperf", type=Path, metavar="PATH",
                        help="write the timings as a pyperf JSON file (python -m pyperf "
                             "compare_to A.json B.json compares two runs)")
    args = parser.parse_args(argv)
    result = run_benchmarks(quick=args.quick)
    print(format_table(result))
    suite = result.pop("pyperf")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    if args.pyperf:
        suite.dump(str(args.pyperf), replace=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
