"""The episode runner: a frozen victim against a scenario's adversaries, N episodes, records out.

Determinism: episode ``i`` of a run seeded ``s`` samples its layout with
``episode_seed(s, i)``, and episodes are played in fixed chunks of ``CHUNK`` consecutive
indices, each chunk in lockstep with one batched policy call per step. A chunk's result depends
only on the chunk, so the records are identical whatever the worker count, the backend or the
completion order. Records are written to ``episodes.jsonl`` in index order as soon as the prefix
before them is complete, flushed per episode; ``--resume`` keeps the complete prefix and replays
only what is missing.
"""

from __future__ import annotations

import json
import math
import os
import signal
import time
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from advtest.harness.records import EpisodeRecord, iter_records
from advtest.harness.seeding import episode_seed
from advtest.spaces import ENV_VERSION

#: Episodes per lockstep chunk: the unit of work and of determinism.
CHUNK = 16
ADVERSARY_KINDS = ("none", "random", "scripted-exit", "zero-sum", "safe")


class RunError(Exception):
    """A run cannot start or continue (bad input, unwritable output, mismatched resume)."""


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines a run's records."""

    scenario: str
    victim: str = "victim"
    adversary: str = "none"
    episodes: int = 100
    seed: int = 0

    def chunks(self) -> list[int]:
        """Chunk start indices."""
        return list(range(0, self.episodes, CHUNK))


@dataclass(frozen=True)
class EpisodeRandom:
    """A scripted adversary kind whose streams draw from per-episode RNGs.

    ``random``: held random actions; ``scripted-exit``: a neighbour that pulls out. The
    streams do not depend on batching.
    """

    kind: str = "random"
    per_episode_rng = True

    def drivers(self, rngs: dict[int, np.random.Generator]) -> Any:
        """The lockstep adversary for one chunk of episodes."""
        from advtest.agents.scripted import EpisodeDrivers, HeldRandomDriver, ScriptedExitDriver

        make = HeldRandomDriver if self.kind == "random" else ScriptedExitDriver
        return EpisodeDrivers(lambda rng, dt_s: make(rng, dt_s), rngs)



@dataclass
class _Policies:
    victim: Any
    adversary: Any
    victim_sha256: str | None
    adversary_sha256: str | None


_WORKER: dict[str, Any] = {}


#: ``{name: predictor}``: objects used for the spec's victim or adversary of that name instead
#: of loading one (a hook for tests and embedding; the name is what the records show).
Predictors = Mapping[str, Any]


def load_run_policies(spec: RunSpec, predictors: Predictors | None = None) -> _Policies:
    """Load the victim and the adversary of a run (raises PolicyError with a clear message)."""
    from advtest.agents.policies import load_policy
    from advtest.envs.adversarial import adversary_observation_space
    from advtest.envs.parking import action_space, victim_observation_space

    given = dict(predictors or {})
    if spec.victim in given:
        victim_predictor, victim_sha = given[spec.victim], None
    else:
        victim = load_policy(spec.victim, victim_observation_space(), action_space())
        victim_predictor, victim_sha = victim.predictor, victim.sha256
    adversary: Any = None
    adversary_sha = None
    if spec.adversary in given:
        adversary = given[spec.adversary]
    elif spec.adversary in ("random", "scripted-exit"):
        adversary = EpisodeRandom(spec.adversary)
    elif spec.adversary != "none":
        loaded = load_policy(spec.adversary, adversary_observation_space(), action_space())
        adversary, adversary_sha = loaded.predictor, loaded.sha256
    return _Policies(victim_predictor, adversary, victim_sha, adversary_sha)


def _init_worker(spec: RunSpec, predictors: Predictors | None = None) -> None:
    import torch

    torch.set_num_threads(1)
    from advtest.paths import resolve_scenario
    from advtest.scenario.loader import load_scenario

    _WORKER["spec"] = spec
    _WORKER["scenario"] = load_scenario(resolve_scenario(spec.scenario))
    _WORKER["policies"] = load_run_policies(spec, predictors)


def _init_pool_worker(spec: RunSpec, predictors: Predictors | None = None) -> None:
    # Ctrl-C reaches the whole process group: the parent handles it (saved prefix, exit 130);
    # a worker interrupted in its task queue would print a traceback of its own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _init_worker(spec, predictors)


def play_chunk(start: int, spec: RunSpec | None = None,
               predictors: Predictors | None = None) -> list[dict[str, Any]]:
    """Play the chunk of episodes beginning at ``start``; records as dicts, in index order."""
    if spec is not None and _WORKER.get("spec") != spec:
        _init_worker(spec, predictors)
    return play_episodes(_WORKER["spec"], _WORKER["scenario"], _WORKER["policies"], start)


def play_episodes(spec: RunSpec, scenario: Any, policies: _Policies,
                  start: int) -> list[dict[str, Any]]:
    """Play the chunk beginning at ``start`` of ``spec`` on a loaded scenario and policies.

    The pure core of every backend (and of ``advtest falsify``, which plays specs held in
    memory): records as dicts, in index order.
    """
    from advtest.harness.lockstep import play_lockstep
    from advtest.scenario.sampling import sample_layout

    stop = min(start + CHUNK, spec.episodes)
    seeds = {i: episode_seed(spec.seed, i) for i in range(start, stop)}
    jobs = ((i, sample_layout(scenario, seeds[i])) for i in range(start, stop))
    rngs: dict[int, np.random.Generator] = {}
    adversary = policies.adversary
    if isinstance(adversary, EpisodeRandom):
        adversary = adversary.drivers(rngs)
    records = {}
    for finished in play_lockstep(jobs, policies.victim, adversary, batch=CHUNK,
                                  block_variants=True,
                                  on_reset=lambda key, layout: rngs.__setitem__(
                                      key, np.random.default_rng(seeds[key] ^ 0x5EED))):
        records[finished.key] = record_from_match(finished.match, finished.key, seeds[finished.key],
                                                  spec, scenario.sha256 or "")
    return [asdict(records[i]) for i in sorted(records)]


def record_from_match(match: Any, episode: int, seed: int, spec: RunSpec,
                      scenario_sha256: str) -> EpisodeRecord:
    """The record of a finished match."""
    distance, heading_error = match.victim_errors()
    tally = match.tally
    min_distance = None
    if match.world.adversaries and math.isfinite(tally.min_distance_av_m):
        min_distance = round(tally.min_distance_av_m, 4)
    return EpisodeRecord(
        episode=episode,
        seed=seed,
        scenario=match.layout.scenario,
        scenario_sha256=scenario_sha256,
        scenario_path=spec.scenario,
        run_seed=spec.seed,
        victim=spec.victim,
        adversary=spec.adversary,
        alignment=match.layout.alignment,
        termination=match.termination or "timeout",
        success=match.termination == "success",
        steps=match.steps,
        duration_s=round(match.steps * match.layout.episode.dt_s, 4),
        alignment_error_deg=round(math.degrees(heading_error), 4),
        position_error_m=round(distance, 4),
        reverse_changes=match.world.victim.state.reverse_changes,
        adversary_collisions=dict(tally.adversary_collisions),
        victim_hit=tally.victim_hit,
        block_time_steps=tally.block_time_steps,
        min_distance_av_m=min_distance,
        fault=getattr(match, "fault_description", None),
        trajectory=match.trajectory(),
        victim_impact_speed_m_s=tally.victim_impact_speed_m_s,
        victim_impact_with=tally.victim_impact_with,
        contacts=list(tally.contacts),
        contact_count=tally.contact_count,
        adversary_displacement_m=[round(m, 3) for m in tally.adversary_displacement_m],
        invariant_violations=tally.invariant_violations,
        invariant_detail=tally.invariant_detail,
        env_version=ENV_VERSION,
        block_time_by_rule=tally.block_time_by_rule,
        layout=match.layout.to_dict(),
    )


@dataclass
class RunOutcome:
    """What a run produced."""

    spec: RunSpec
    records: list[EpisodeRecord]
    wall_time_s: float
    victim_sha256: str | None
    adversary_sha256: str | None
    scenario_sha256: str
    resumed_from: int = 0
    notes: list[str] = field(default_factory=list)


def _existing_prefix(path: Path, spec: RunSpec, scenario_sha: str) -> list[EpisodeRecord]:
    """Complete records already in ``path`` (index prefix), checked against the spec."""
    records = []
    for i, record in enumerate(iter_records(path)):
        if record.episode != i:
            break
        if (record.run_seed, record.scenario_sha256, record.victim, record.adversary) != (
            spec.seed, scenario_sha, spec.victim, spec.adversary
        ):
            raise RunError(
                f"{path}: cannot resume: its records come from another run (seed, scenario, "
                "victim or adversary differ); use another --out or drop --resume")
        records.append(record)
    return records[: spec.episodes]


def execute(spec: RunSpec, out: Path, *, workers: int = 1, backend: str = "local",
            resume: bool = False, address: str | None = None, progress: bool = True,
            label: str | None = None, predictors: Predictors | None = None) -> RunOutcome:
    """Run ``spec`` writing ``out/episodes.jsonl``; returns the records in index order.

    ``predictors`` maps a victim or adversary name of ``spec`` to a predictor object used
    instead of loading that policy (it must be picklable for worker processes or Ray).
    """
    from advtest.paths import resolve_scenario
    from advtest.progress import progress_bar
    from advtest.scenario.loader import load_scenario

    scenario = load_scenario(resolve_scenario(spec.scenario))  # ScenarioError: located, clean
    policies = load_run_policies(spec, predictors)  # PolicyError before any episode runs
    scenario_sha = scenario.sha256 or ""
    try:
        out.mkdir(parents=True, exist_ok=True)
        path = out / "episodes.jsonl"
        done: list[EpisodeRecord] = []
        if resume and path.exists():
            done = _existing_prefix(path, spec, scenario_sha)
        # Rewrite the verified prefix (drops a torn last line or a partial tail).
        with path.open("w", encoding="utf-8") as handle:
            for record in done:
                handle.write(record.to_json() + "\n")
        handle = path.open("a", encoding="utf-8")
    except OSError as exc:
        raise RunError(f"{out}: cannot write results: {exc.strerror or exc}") from None

    start_time = time.time()
    resumed_from = len(done)
    first_chunk = (resumed_from // CHUNK) * CHUNK
    chunks = [c for c in spec.chunks() if c >= first_chunk]
    kept = {"success": 0, "failure": 0}
    records = [_slim(r, kept) for r in done]
    bar = progress_bar(spec.episodes, initial=resumed_from, desc=label or spec.adversary,
                       unit="ep", disable=not progress)
    successes = sum(r.success for r in records)
    try:
        for chunk_records in _chunk_results(spec, chunks, workers, backend, address,
                                            predictors):
            for data in chunk_records:
                record = EpisodeRecord.from_dict(data)
                if record.episode < len(records):
                    continue  # replayed part of a resumed chunk: already on disk
                handle.write(record.to_json() + "\n")
                handle.flush()
                records.append(_slim(record, kept))
                successes += record.success
                bar.update(1)
                bar.set_postfix(success=f"{successes / len(records):.1%}")
    finally:
        handle.close()
        bar.close()
    # The shas of what was loaded (None for given predictors and for random/scripted agents).
    return RunOutcome(spec, records, time.time() - start_time, policies.victim_sha256,
                      policies.adversary_sha256, scenario_sha, resumed_from)


#: Per outcome (success / failure), how many records keep their trajectory and scene in
#: memory: reports draw the first ones by index; the file on disk always keeps everything.
KEEP_TRAJECTORIES = 8


def _slim(record: EpisodeRecord, kept: dict[str, int]) -> EpisodeRecord:
    """Drop the trajectory and scene of records past the first few of each outcome.

    Bounded memory over long runs (about 0.1 MB per episode otherwise).
    """
    key = "success" if record.success else "failure"
    if kept[key] < KEEP_TRAJECTORIES:
        kept[key] += 1
        return record
    record.trajectory, record.layout = {}, {}
    return record


def _chunk_results(spec: RunSpec, chunks: list[int], workers: int, backend: str,
                   address: str | None, predictors: Predictors | None = None,
                   ) -> Iterator[list[dict[str, Any]]]:
    """Chunk results in chunk order, computed by the chosen backend."""
    if backend == "ray":
        yield from _ray_results(spec, chunks, address, workers, predictors)
        return
    if backend != "local":
        raise RunError(f"unknown backend {backend!r}: use local or ray")
    if workers <= 1 or len(chunks) <= 1:
        _init_worker(spec, predictors)
        for start in chunks:
            yield play_chunk(start)
        return
    yield from _ordered(
        lambda pool, start: pool.submit(play_chunk, start),
        ProcessPoolExecutor(max_workers=workers, initializer=_init_pool_worker,
                            initargs=(spec, predictors)),
        chunks, workers, spec.episodes)


def _ordered(submit: Callable[[Any, int], Future], pool: ProcessPoolExecutor,
             chunks: list[int], workers: int, episodes: int) -> Iterator[list[dict[str, Any]]]:
    """Submit a bounded window of chunks and yield results in chunk order."""
    results: dict[int, list[dict[str, Any]]] = {}
    futures: dict[Future, int] = {}
    queue = list(chunks)
    next_index = 0
    try:
        while next_index < len(chunks):
            while queue and len(futures) < 2 * workers:
                start = queue.pop(0)
                futures[submit(pool, start)] = start
            finished, _ = wait(list(futures), return_when=FIRST_COMPLETED)
            for future in finished:
                start = futures.pop(future)
                try:
                    results[start] = future.result()
                except Exception as exc:  # a dead worker surfaces here (BrokenProcessPool)
                    # A killed worker breaks the whole pool: every chunk in flight is lost, and
                    # which of them the dead worker held is unknown, so name them all.
                    lost = sorted([start, *futures.values()])
                    saved = chunks[next_index]
                    raise RunError(
                        f"worker failed while playing episodes {lost[0]}.."
                        f"{min(lost[-1] + CHUNK, episodes) - 1} "
                        f"({type(exc).__name__}: {' '.join(str(exc).split())}); the records "
                        f"before episode {saved} are saved, rerun with --resume") from None
            while next_index < len(chunks) and chunks[next_index] in results:
                yield results.pop(chunks[next_index])
                next_index += 1
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _ray_results(spec: RunSpec, chunks: list[int], address: str | None, workers: int,
                 predictors: Predictors | None = None) -> Iterator[list[dict[str, Any]]]:
    try:
        import ray
    except ImportError:
        raise RunError('the ray backend needs Ray: pip install "advtest[ray]"') from None
    if not ray.is_initialized():
        if address:
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        else:
            ray.init(num_cpus=max(1, workers), ignore_reinit_error=True, log_to_driver=False,
                     include_dashboard=False)
    remote = ray.remote(num_cpus=1)(play_chunk)
    refs = {start: remote.remote(start, spec, predictors) for start in chunks}
    for start in chunks:
        yield ray.get(refs[start])


def default_workers() -> int:
    """The core count (the default of ``--workers``)."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else (os.cpu_count() or 1))


def write_results(out: Path, conditions: dict[str, dict[str, Any]],
                  provenance: dict[str, Any], notes: str | None = None) -> dict[str, Any]:
    """Write ``results.json`` and return it."""
    results: dict[str, Any] = {"conditions": conditions, "provenance": provenance}
    if notes:
        results["notes"] = notes
    (out / "results.json").write_text(json.dumps(results, indent=2, allow_nan=False) + "\n",
                                      encoding="utf-8")
    return results
