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

import contextlib
import json
import math
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from advtest.agents.policies import PolicyError, load_policy
from advtest.agents.scripted import episode_drivers
from advtest.fileio import NotRegularFileError, check_regular, read_regular_text
from advtest.harness.records import EpisodeRecord, RecordError, iter_records
from advtest.harness.seeding import episode_seed
from advtest.interrupts import deferred
from advtest.paths import DEFAULT_VICTIM, resolve_scenario
from advtest.progress import progress_bar
from advtest.scenario.loader import load_scenario
from advtest.scenario.sampling import sample_layout
from advtest.scenario.spec import MAX_EPISODE_STEPS
from advtest.spaces import ENV_VERSION

# Imported inside the functions that play or start workers: advtest.envs and harness.lockstep
# (pymunk), torch and ray, so that importing the runner (the CLI's error reporting, the pytest
# plugin, report rebuilding) stays free of them; fcntl and ctypes where the platform may lack them.

#: Episodes per lockstep chunk: the unit of work and of determinism.
CHUNK = 16
ADVERSARY_KINDS = ("none", "random", "scripted-exit", "zero-sum", "safe", "zero-sum-family",
                   "safe-family")


class RunError(Exception):
    """A run cannot start or continue (bad input, unwritable output, mismatched resume)."""


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines a run's records."""

    scenario: str
    victim: str = DEFAULT_VICTIM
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
        return episode_drivers(self.kind, rngs)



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
    from advtest.envs.adversarial import adversary_observation_space
    from advtest.envs.parking import action_space, victim_observation_space

    given = dict(predictors or {})
    for role, name in (("victim", spec.victim), ("adversary", spec.adversary)):
        if name not in given:
            _check_policy_path(role, name)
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


def _check_policy_path(role: str, name: str) -> None:
    """Refuse a policy path that is not a regular file before anything opens it.

    ``open()`` of a FIFO blocks until a writer appears, and a device never ends: both would
    hang the loader. Kinds (``victim``, ``random``, ...) are not paths and pass.
    """
    if not name.endswith(".zip"):
        return
    try:
        check_regular(name)
    except NotRegularFileError as exc:
        raise PolicyError(f"--{role} {exc}") from None
    except OSError:
        return  # missing or unreadable: the loader says which, with its own message


def _init_worker(spec: RunSpec, predictors: Predictors | None = None) -> None:
    import torch

    torch.set_num_threads(1)

    _WORKER["spec"] = spec
    _WORKER["scenario"] = load_scenario(resolve_scenario(spec.scenario))
    _WORKER["policies"] = load_run_policies(spec, predictors)


def _init_pool_worker(spec: RunSpec, predictors: Predictors | None = None,
                      parent_pid: int | None = None) -> None:
    # Ctrl-C reaches the whole process group: the parent handles it (saved prefix, exit 130);
    # a worker interrupted in its task queue would print a traceback of its own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # The parent may have a SIGTERM handler of its own (the CLI's); a worker just dies.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if parent_pid is not None:
        die_with_parent(parent_pid)
    _init_worker(spec, predictors)


#: Seconds between checks of the parent-watch thread (where prctl is not available).
PARENT_POLL_S = 0.5


def die_with_parent(parent_pid: int) -> str:
    """Make this process exit when ``parent_pid`` (its parent) dies, however it dies.

    On Linux the kernel delivers SIGKILL on the parent's death (``prctl(PR_SET_PDEATHSIG)``),
    so even a SIGKILLed parent leaves no orphan; elsewhere a daemon thread polls the parent
    pid. Returns the mechanism used (``prctl`` or ``thread``).
    """
    mechanism = "thread"
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            pr_set_pdeathsig = 1
            if libc.prctl(pr_set_pdeathsig, int(signal.SIGKILL), 0, 0, 0) == 0:
                mechanism = "prctl"
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before the death signal was armed
        os._exit(1)
    if mechanism == "thread":
        def watch() -> None:
            while True:
                time.sleep(PARENT_POLL_S)
                if os.getppid() != parent_pid:
                    os._exit(1)

        threading.Thread(target=watch, name="advtest-parent-watch", daemon=True).start()
    return mechanism


def play_chunk(start: int, spec: RunSpec | None = None,
               predictors: Predictors | None = None) -> list[dict[str, Any]]:
    """Play the chunk of episodes beginning at ``start``; records as dicts, in index order."""
    if spec is not None and _WORKER.get("spec") != spec:
        _init_worker(spec, predictors)
    return play_episodes(_WORKER["spec"], _WORKER["scenario"], _WORKER["policies"], start)


def play_episodes(spec: RunSpec, scenario: Any, policies: _Policies,
                  start: int) -> list[dict[str, Any]]:
    """Play the chunk beginning at ``start`` of ``spec`` on a loaded scenario and policies.

    The pure core of every backend: records as dicts, in index order.
    """
    stop = min(start + CHUNK, spec.episodes)
    return play_cases([(spec, scenario, i) for i in range(start, stop)], policies)


def play_cases(cases: Sequence[tuple[RunSpec, Any, int]],
               policies: _Policies) -> list[dict[str, Any]]:
    """Play episode ``i`` of each ``(run spec, loaded scenario, i)``, ``CHUNK`` at a time.

    Each episode is played exactly as in its own run (layout from ``episode_seed(spec.seed,
    i)``, the same per-episode adversary RNG), in lockstep batches of up to ``CHUNK`` episodes.
    Used by :func:`play_episodes` and by ``advtest falsify`` and ``advtest estimate``, which
    play fixed specs held in memory. Returns records as dicts, in the order of ``cases``.
    """
    from advtest.harness.lockstep import play_lockstep

    # The lockstep key of a case (what a ``predict_for(keys)`` adversary sees) is its episode
    # index when the indices are distinct (a run's chunk), else its position in ``cases``.
    indices = [i for _, _, i in cases]
    keys = indices if len(set(indices)) == len(indices) else list(range(len(cases)))
    position = {key: k for k, key in enumerate(keys)}
    seeds = {key: episode_seed(spec.seed, i) for key, (spec, _, i) in zip(keys, cases,
                                                                            strict=True)}

    def bounded(key: int) -> tuple[int, Any]:
        layout = sample_layout(cases[position[key]][1], seeds[key])
        check_episode_steps(layout.episode.max_steps)
        return key, layout

    jobs = (bounded(key) for key in keys)
    rngs: dict[int, np.random.Generator] = {}
    adversary = policies.adversary
    if isinstance(adversary, EpisodeRandom):
        adversary = adversary.drivers(rngs)
    victim = guard_predictor(policies.victim, "victim")
    adversary = None if adversary is None else guard_predictor(adversary, "adversary")
    records = {}
    for finished in play_lockstep(jobs, victim, adversary, batch=CHUNK,
                                  block_variants=True,
                                  on_reset=lambda key, layout: rngs.__setitem__(
                                      key, np.random.default_rng(seeds[key] ^ 0x5EED))):
        match = finished.match
        if match.termination == "policy_fault":
            # A guard that replaced a failed call by NaN rows knows the real cause; the faults
            # of this step are yielded before the next policy call, so the guard still holds it.
            for guard in (victim, adversary):
                described = getattr(match, "fault_description", None) or ""
                if guard is not None and guard.error and described.startswith(guard.who):
                    match.fault_description = guard.error
                    break
        spec, scenario, index = cases[position[finished.key]]
        records[position[finished.key]] = record_from_match(match, index, seeds[finished.key],
                                                            spec, scenario.sha256 or "")
    return [records[k].to_dict() for k in sorted(records)]


def check_episode_steps(max_steps: int) -> None:
    """Refuse an episode longer than ``MAX_EPISODE_STEPS`` control steps (RunError)."""
    if not 0 <= max_steps <= MAX_EPISODE_STEPS:
        raise RunError(f"an episode of {max_steps} control steps is longer than the "
                       f"{MAX_EPISODE_STEPS} allowed (episode.timeout x episode.control_hz)")


class GuardedPredictor:
    """A predictor whose failures become policy faults of the batch instead of a crash.

    A call that raises, returns None or something that is not ``(actions, state)``, or a
    batch of the wrong size gives NaN rows (which the lockstep loop records as a policy fault
    of each episode of the batch) and keeps a one-line description in ``error`` until the
    next call. Healthy calls pass through unchanged.
    """

    def __init__(self, inner: Any, who: str) -> None:
        self.inner, self.who = inner, who
        self.error: str | None = None

    def _checked(self, call: Callable[[], Any], rows: int) -> np.ndarray:
        self.error = None
        try:
            result = call()
        except Exception as exc:  # noqa: BLE001 - any failure of user code is a policy fault
            return self._fail(rows, f"raised {type(exc).__name__}: {' '.join(str(exc).split())}")
        try:
            actions = np.asarray(result, dtype=np.float32)
        except (TypeError, ValueError) as exc:
            return self._fail(rows, f"returned actions that are not numbers ({exc})")
        if result is None or actions.size == 0 or actions.size % rows:
            return self._fail(rows, f"returned {'None' if result is None else actions.shape} "
                                    f"for a batch of {rows} observations")
        return actions.reshape(rows, -1)

    def _fail(self, rows: int, what: str) -> np.ndarray:
        self.error = f"{self.who} policy {what}"[:300]
        return np.full((rows, 4), np.nan, dtype=np.float32)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """The inner policy's actions for a batch, or NaN rows if it failed."""
        def call() -> Any:
            result = self.inner.predict(observation, deterministic=deterministic)
            if not (isinstance(result, tuple) and len(result) == 2):
                raise TypeError(f"predict returned {type(result).__name__}, expected "
                                "(actions, state)")
            return result[0]

        return self._checked(call, len(observation)), None


class _GuardedForKeys(GuardedPredictor):
    """``GuardedPredictor`` of a ``predict_for`` agent (per-episode driver streams)."""

    def predict_for(self, keys: list[Any], observations: np.ndarray,
                    dt_s: float = 0.1) -> np.ndarray:
        """The inner agent's actions for these (episode, adversary) keys, or NaN rows."""
        return self._checked(lambda: self.inner.predict_for(keys, observations, dt_s),
                             len(keys))


def guard_predictor(predictor: Any, who: str) -> GuardedPredictor:
    """``predictor`` wrapped so that its failures are recorded policy faults."""
    if isinstance(predictor, GuardedPredictor):
        return predictor
    cls = _GuardedForKeys if hasattr(predictor, "predict_for") else GuardedPredictor
    return cls(predictor, who)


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
        trajectory=match.trajectory(),  # decimated by Match: at most 301 poses a vehicle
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
    try:
        for i, record in enumerate(iter_records(path)):
            if record.episode != i:
                break
            if (record.run_seed, record.scenario_sha256, record.victim, record.adversary) != (
                spec.seed, scenario_sha, spec.victim, spec.adversary
            ):
                raise RunError(
                    f"{path}: cannot resume: its records come from another run (seed, "
                    "scenario, victim or adversary differ); use another --out or drop --resume")
            records.append(record)
    except RecordError as exc:
        raise RunError(f"cannot resume: {exc}; fix or remove that line, or drop --resume"
                       ) from None
    if len(records) > spec.episodes:
        raise RunError(
            f"{path}: cannot resume: it holds {len(records)} episodes, more than --episodes "
            f"{spec.episodes}; give --episodes {len(records)}, or another --out")
    return records


#: The file in ``--out`` that names a run's inputs, so that ``--resume`` can refuse others.
RUN_FILE = "run.json"
#: The key of ``run.json`` that holds a complete run's wall time over all its sessions.
WALL_TIME_KEY = "wall_time_s"
#: The lock file in ``--out``, held for the whole run.
LOCK_FILE = ".advtest.lock"


def run_inputs(spec: RunSpec, scenario_sha: str, policies: _Policies) -> dict[str, Any]:
    """What determines a run's records: written to ``run.json``, compared on ``--resume``."""
    return {
        "scenario": spec.scenario,
        "scenario_sha256": scenario_sha,
        "victim": spec.victim,
        "victim_sha256": policies.victim_sha256,
        "adversary": spec.adversary,
        "adversary_sha256": policies.adversary_sha256,
        "seed": spec.seed,
        "episodes": spec.episodes,
    }


_WHAT = {
    "scenario_sha256": "the scenario file's content (sha256)",
    "victim_sha256": "the victim policy's content (sha256)",
    "adversary_sha256": "the adversary policy's content (sha256)",
    "victim": "the victim",
    "adversary": "the adversary",
    "seed": "the seed (--seed)",
    "episodes": "the episode count (--episodes)",
}


def _short(value: Any) -> str:
    text = str(value)
    is_sha = len(text) == 64 and all(c in "0123456789abcdef" for c in text)
    return f"{text[:12]}..." if is_sha else text


def resume_changes(before: Mapping[str, Any], now: Mapping[str, Any]) -> list[str]:
    """What differs between a run's recorded inputs and this one's, one phrase per input."""
    changes = []
    for key in ("scenario_sha256", "victim_sha256", "adversary_sha256", "victim", "adversary",
                "seed", "episodes"):
        if before.get(key) != now.get(key):
            changes.append(f"{_WHAT[key]} changed ({_short(before.get(key))} -> "
                           f"{_short(now.get(key))})")
    return changes


def _read_run_file(path: Path) -> dict[str, Any] | None:
    if not path.exists():
        return None
    try:
        data = json.loads(read_regular_text(path))
    except (OSError, ValueError) as exc:
        raise RunError(f"{path}: cannot resume: unreadable run file ({exc})") from None
    if not isinstance(data, dict):
        raise RunError(f"{path}: cannot resume: not a run file (expected a JSON object)")
    return data


def _write_json_atomic(path: Path, data: Mapping[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)


_LOCKS: dict[str, tuple[int, int]] = {}


def _forget_locks_in_child() -> None:
    """In a forked child (a pool worker): close the inherited lock descriptors.

    A flock belongs to the open file, which a fork shares: a worker that outlived its run
    would keep the folder locked. Closing the child's copies never unlocks the parent's.
    """
    for fd, _ in _LOCKS.values():
        with contextlib.suppress(OSError):
            os.close(fd)
    _LOCKS.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_locks_in_child)


@contextlib.contextmanager
def out_lock(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the output folder ``out`` (created if missing).

    A second run into the same folder, from any process, fails at once with a RunError that
    names the folder (and the pid holding it) instead of interleaving its records. Re-entrant
    within one process (``advtest run`` locks the folder, then ``execute`` locks it again).
    The lock is ``flock`` on ``out/.advtest.lock``; the kernel drops it when the holder dies.
    """
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        key = str(out.resolve())
        held = _LOCKS.get(key)
        if held is None:
            fd = os.open(out / LOCK_FILE, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0),
                         0o644)
    except OSError as exc:
        raise RunError(f"{out}: cannot write results: {exc.strerror or exc}") from None
    if held is not None:  # this process holds it already
        _LOCKS[key] = (held[0], held[1] + 1)
        try:
            yield
        finally:
            fd, depth = _LOCKS[key]
            _LOCKS[key] = (fd, depth - 1)
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "?"
        os.close(fd)
        raise RunError(f"{out}: another advtest run (pid {holder}) is writing into this "
                       "folder; wait for it to end or use another --out") from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _LOCKS[key] = (fd, 1)
        yield
    except BaseException:
        if created:  # a run refused before it wrote anything leaves no folder behind
            with contextlib.suppress(OSError):
                if [p.name for p in out.iterdir()] == [LOCK_FILE]:
                    (out / LOCK_FILE).unlink()
                    out.rmdir()
        raise
    finally:
        _LOCKS.pop(key, None)
        os.close(fd)  # releases the flock


def execute(spec: RunSpec, out: Path, *, workers: int = 1, backend: str = "local",
            resume: bool = False, address: str | None = None, progress: bool = True,
            label: str | None = None, predictors: Predictors | None = None) -> RunOutcome:
    """Run ``spec`` writing ``out/episodes.jsonl``; returns the records in index order.

    ``predictors`` maps a victim or adversary name of ``spec`` to a predictor object used
    instead of loading that policy (it must be picklable for worker processes or Ray).
    The folder is locked for the whole run (see ``out_lock``); ``out/run.json`` records the
    run's inputs, and ``resume`` refuses to continue a run whose inputs differ.
    """
    with out_lock(out):
        return _execute(spec, out, workers=workers, backend=backend, resume=resume,
                        address=address, progress=progress, label=label, predictors=predictors)


def _execute(spec: RunSpec, out: Path, *, workers: int, backend: str, resume: bool,
             address: str | None, progress: bool, label: str | None,
             predictors: Predictors | None) -> RunOutcome:
    scenario = load_scenario(resolve_scenario(spec.scenario))  # ScenarioError: located, clean
    check_episode_steps(scenario.episode.to_settings().max_steps)
    policies = load_run_policies(spec, predictors)  # PolicyError before any episode runs
    scenario_sha = scenario.sha256 or ""
    inputs = run_inputs(spec, scenario_sha, policies)
    path = out / "episodes.jsonl"
    try:
        check_regular(path)
    except NotRegularFileError as exc:
        raise RunError(f"cannot write results: {exc}") from None
    except OSError:
        pass  # missing (or a dangling link): written below
    done: list[EpisodeRecord] = []
    earlier_s = 0.0  # wall time of the sessions whose records a resume keeps
    if resume and path.exists():
        before = _read_run_file(out / RUN_FILE)
        if before is not None:
            changes = resume_changes(before, inputs)
            if changes:
                raise RunError(f"{out}: cannot resume: {'; '.join(changes)}; resume with the "
                               "run's own inputs, or use another --out")
        done = _existing_prefix(path, spec, scenario_sha)
        if done and before is not None:
            earlier_s = float(before.get(WALL_TIME_KEY) or 0.0)
    # Whether the time of every session that played the kept records is known (a folder from
    # before run.json kept wall times, or with its run.json lost, has records of unknown time).
    timed = not done or earlier_s > 0.0
    try:
        _write_json_atomic(out / RUN_FILE, inputs)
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
    # A complete run plays nothing (not even its last, partial chunk again).
    chunks = [c for c in spec.chunks() if c >= first_chunk] if resumed_from < spec.episodes \
        else []
    kept = {"success": 0, "failure": 0}
    records = [_slim(r, kept) for r in done]
    bar = progress_bar(spec.episodes, initial=resumed_from, desc=label or spec.adversary,
                       unit="ep", disable=not progress)
    successes = sum(r.success for r in records)
    finished = False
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
                # The postfix first: update() may write the line (the last one included).
                bar.set_postfix(success=f"{successes / len(records):.1%}")
                bar.update(1)
        finished = True
    finally:
        handle.close()
        bar.close()
        session_s = time.time() - start_time
        if not finished and timed and len(records) > resumed_from:
            # Interrupted: keep this session's time beside its records, so that a resume
            # reports the time of every session that played the run (best effort).
            with deferred(), contextlib.suppress(OSError):
                _write_json_atomic(out / RUN_FILE, {
                    **inputs, WALL_TIME_KEY: round(earlier_s + session_s, 3)})
    # A resume that played nothing keeps the run's recorded time exactly (its own few
    # milliseconds of loading are not the run's).
    wall_s = earlier_s if not chunks and earlier_s > 0.0 else earlier_s + session_s
    try:
        # Complete: the run file keeps the wall time of every session that played it, so that
        # a resume which replays nothing reports the run's time, not its own; where some
        # session's time is unknown (see ``timed``) no time is recorded, and each resume
        # reports what it measured itself.
        _write_json_atomic(out / RUN_FILE, {**inputs, WALL_TIME_KEY: round(wall_s, 3)}
                           if timed else inputs)
    except OSError as exc:
        raise RunError(f"{out}: cannot write results: {exc.strerror or exc}") from None
    # The shas of what was loaded (None for given predictors and for random/scripted agents).
    return RunOutcome(spec, records, wall_s, policies.victim_sha256,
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
    with deferred():
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_init_pool_worker,
                                   initargs=(spec, predictors, os.getpid()))
    yield from _ordered(lambda pool, start: pool.submit(play_chunk, start), pool, chunks,
                        workers, spec.episodes)


def _ordered(submit: Callable[[Any, int], Future], pool: ProcessPoolExecutor,
             chunks: list[int], workers: int, episodes: int) -> Iterator[list[dict[str, Any]]]:
    """Submit a bounded window of chunks and yield results in chunk order."""
    results: dict[int, list[dict[str, Any]]] = {}
    futures: dict[Future, int] = {}
    queue = list(chunks)
    next_index = 0
    try:
        while next_index < len(chunks):
            # Submitting starts worker processes and queue threads: a SIGTERM is held back
            # until that is done (advtest.interrupts).
            with deferred():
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
    except BaseException:
        # Interrupted (Ctrl-C, SIGTERM, a failed worker, the consumer gone): the chunks in
        # flight are lost anyway, so stop the workers now rather than after their chunk.
        _stop_workers(pool)
        raise
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """SIGTERM every live worker process of ``pool`` (they exit at once: default handler)."""
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            if process.is_alive():
                process.terminate()


#: Seconds to wait for a TCP connection to a Ray cluster's address before giving up.
RAY_CONNECT_TIMEOUT_S = 10.0
#: The address a local Ray instance binds to: loopback only, never an external interface.
RAY_LOCAL_NODE_IP = "127.0.0.1"


def _one_line(exc: BaseException, limit: int = 240) -> str:
    """``Type: first line of the message``, for errors whose text holds remote tracebacks."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    first = lines[0] if lines else ""
    return f"{type(exc).__name__}: {first}"[:limit]


def _check_reachable(address: str, timeout_s: float) -> None:
    """RunError unless a TCP connection to ``host:port`` opens within ``timeout_s``."""
    target = address.split("://", 1)[-1]
    if target in ("auto", "local") or ":" not in target:
        return  # Ray resolves these itself
    host, _, port_text = target.rpartition(":")
    try:
        port = int(port_text)
    except ValueError:
        raise RunError(f"Ray address {address!r} is not host:port") from None
    try:
        with socket.create_connection((host.strip("[]"), port), timeout=timeout_s):
            pass
    except OSError as exc:
        why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise RunError(f"cannot reach the Ray cluster at {address} ({why} within "
                       f"{timeout_s:g} s); is it running?") from None


@contextlib.contextmanager
def _ray_loopback() -> Iterator[None]:
    """Make a local Ray start keep ``127.0.0.1`` (its servers then listen on loopback only).

    On Linux Ray replaces a loopback node address by the machine's external one unless
    "clusters" are disabled (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, read at import as
    ``ray_constants.ENABLE_RAY_CLUSTER``); both are set for the start, then restored. The
    GCS, raylet and workers started meanwhile inherit the setting.
    """
    from ray._private import ray_constants

    name = getattr(ray_constants, "ENABLE_RAY_CLUSTERS_ENV_VAR",
                   "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER")
    before_env = os.environ.get(name)
    before_flag = getattr(ray_constants, "ENABLE_RAY_CLUSTER", None)
    os.environ[name] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        if before_env is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = before_env
        if before_flag is not None:
            ray_constants.ENABLE_RAY_CLUSTER = before_flag


def ray_init(address: str | None, workers: int, *,
             connect_timeout_s: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Connect to a Ray cluster (``address`` or ``RAY_ADDRESS``) or start a local one.

    A local instance is pinned to ``127.0.0.1``. Every failure is one RunError line.
    """
    import ray

    if ray.is_initialized():
        return
    address = address or os.environ.get("RAY_ADDRESS") or None
    try:
        if address:
            _check_reachable(address, connect_timeout_s)
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        else:
            with _ray_loopback():
                ray.init(num_cpus=max(1, workers), ignore_reinit_error=True,
                         log_to_driver=False, include_dashboard=False,
                         _node_ip_address=RAY_LOCAL_NODE_IP)
    except RunError:
        raise
    except Exception as exc:  # noqa: BLE001 - Ray raises many types; the user needs one line
        where = f"the Ray cluster at {address}" if address else "a local Ray instance"
        raise RunError(f"cannot start or reach {where}: {_one_line(exc)}") from None


def _ray_results(spec: RunSpec, chunks: list[int], address: str | None, workers: int,
                 predictors: Predictors | None = None) -> Iterator[list[dict[str, Any]]]:
    try:
        import ray
    except ImportError:
        raise RunError('the ray backend needs Ray: pip install "advtest[ray]"') from None
    ray_init(address, workers)
    try:
        remote = ray.remote(num_cpus=1)(play_chunk)
        refs = {start: remote.remote(start, spec, predictors) for start in chunks}
    except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable predictor
        raise RunError(f"cannot submit the run to Ray: {_one_line(exc)}") from None
    for start in chunks:
        try:
            result = ray.get(refs[start])
        except Exception as exc:  # noqa: BLE001 - task error, crashed worker, lost raylet
            cause = getattr(exc, "cause", None)
            if isinstance(cause, RunError | RecordError):
                raise RunError(str(cause)) from None
            # The other chunks are left to finish (their results are dropped) rather than
            # cancelled: ray.cancel racing a task's own completion aborts the driver process
            # in Ray 2.x ("Check failed: it != submissible_tasks_.end()", ray-project/ray
            # #54798), which killed the test session one run in four on a loaded 2-core box.
            raise RunError(
                f"Ray failed while playing episodes {start}.."
                f"{min(start + CHUNK, spec.episodes) - 1} ({_one_line(exc)}); the records "
                f"before episode {start} are saved, rerun with --resume") from None
        yield result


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
