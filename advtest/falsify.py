"""``advtest falsify``: search a scenario's distributions for episodes where the victim fails.

The search is a Hypothesis test over the scenario's *free parameters*: every ``uniform``,
``randint`` and ``choice`` of the spec (lot sizes, target index and alignment, adversary offset
and facing, victim start ...), the placement and facing of randomly placed environment cars,
and, when the adversary or the victim acts at random, the run seed. Each example is turned into
a *fixed* scenario (no distribution left, see :func:`advtest.scenario.fix_layout_spec`) and
played as exactly the one-episode run ``advtest run FILE --episodes 1 --seed S`` would play
(episode seed ``episode_seed(S, 0)``, the same per-episode adversary RNG), so what the search
finds reproduces. ``hypothesis.target`` steers toward large final position errors and small
adversary-victim distances; Hypothesis then shrinks each kind of failure (victim collision,
timeout, policy fault) to a minimal example.

For every minimal failing case the fixed scenario is written to ``OUT/<name>-falsified-<k>.yaml``,
validated, replayed with the runner to confirm the failure, and its replay command printed. The
search is deterministic for a ``--seed`` (``hypothesis.seed``, no example database) and a given
advtest version: Hypothesis also mixes literal constants of the imported local modules into its
draws, so editing the code (or calling ``falsify_command`` inside a larger Python session) can
change which examples a seed explores. Whatever it finds always reproduces.
"""

from __future__ import annotations

import math
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, Phase, given, reject, settings, target
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

from advtest.harness.records import EpisodeRecord
from advtest.scenario.spec import ScenarioSpec

#: Largest run seed the search draws (when a seed matters at all).
MAX_RUN_SEED = 1_000_000
_DISTRIBUTIONS = ("uniform", "randint", "choice")


class _Failure(Exception):
    """The victim did not park (base of the per-termination kinds Hypothesis tells apart)."""


class _VictimCollision(_Failure):
    pass


class _Timeout(_Failure):
    pass


class _PolicyFault(_Failure):
    pass


_KINDS: dict[str, type[_Failure]] = {
    "victim_collision": _VictimCollision,
    "timeout": _Timeout,
    "policy_fault": _PolicyFault,
}


@dataclass
class FailingCase:
    """A minimal failing case of the search.

    Attributes:
        spec: The fixed scenario (no distributions).
        run_seed: The ``--seed`` of its one-episode run.
        record: The episode as the search played it.
        path: Where the scenario was written (after ``write``).
        reproduced: Whether the replay from the written file failed the same way.
    """

    spec: ScenarioSpec
    run_seed: int
    record: EpisodeRecord
    path: Path | None = None
    reproduced: bool = False


# --------------------------------------------------------------------------- free parameters


def _is_distribution(value: Any) -> bool:
    return (isinstance(value, dict) and len(value) == 1
            and next(iter(value)) in _DISTRIBUTIONS)


def _strategy_of(dist: dict[str, Any]) -> st.SearchStrategy[Any]:
    ((kind, args),) = dist.items()
    if kind == "uniform":
        return st.floats(float(args[0]), float(args[1]), allow_nan=False, allow_infinity=False)
    if kind == "randint":
        return st.integers(int(args[0]), int(args[1]))
    return st.sampled_from(list(args))


def _draw_fixed(draw: Any, data: Any) -> Any:
    """A copy of spec data with every distribution replaced by a Hypothesis draw."""
    if _is_distribution(data):
        return draw(_strategy_of(data))
    if isinstance(data, dict):
        return {k: _draw_fixed(draw, v) for k, v in data.items()}
    if isinstance(data, list):
        return [_draw_fixed(draw, v) for v in data]
    return data


def _place_environment(draw: Any, data: dict[str, Any]) -> None:
    """Replace a random placement of parked cars by explicit, drawn slots and facings."""
    from advtest.scenario.checks import free_env_offsets

    env = data.get("environment_vehicles") or {}
    facing = env.get("facing")
    facings = st.sampled_from(["in", "out"])
    if env.get("slots") is not None:
        slots = [{"offset": s["offset"],
                  "facing": s.get("facing") or facing or draw(facings)} for s in env["slots"]]
    else:
        count = int(env.get("count") or 0)
        target = data["target"]
        rows = data["lot"]["rows"]
        side = target.get("row") or rows[0]["side"]
        n_slots = next(int(r["slots"]) for r in rows if r["side"] == side)
        taken = {int(a["slot_offset"]) for a in data.get("adversaries") or []}
        free = free_env_offsets(int(target["index"]), n_slots, int(env.get("within", 2)), taken)
        if count > len(free):
            reject()
        offsets = draw(st.lists(st.sampled_from(free), unique=True, min_size=count,
                                max_size=count)) if count else []
        slots = [{"offset": o, "facing": facing or draw(facings)} for o in sorted(offsets)]
    data["environment_vehicles"] = {"within": env.get("within", 2), "slots": slots}


def fixed_scenarios(spec: ScenarioSpec) -> st.SearchStrategy[ScenarioSpec]:
    """Fixed scenarios within ``spec``'s distributions (its ``expect`` section dropped)."""
    from advtest.scenario.dump import fix_layout_spec, spec_to_data
    from advtest.scenario.errors import ScenarioError

    base = spec_to_data(spec)
    base.pop("expect", None)

    @st.composite
    def draws(draw: Any) -> ScenarioSpec:
        data = _draw_fixed(draw, base)
        _place_environment(draw, data)
        try:
            candidate = ScenarioSpec.model_validate(data)
            # Normalise through the sampler: whatever is left random becomes a value.
            return fix_layout_spec(candidate, candidate.sample(0))
        except ScenarioError:
            reject()
            raise  # unreachable: reject() raises

    return draws()


# --------------------------------------------------------------------------- search


def _random_acting(kind: str) -> bool:
    return kind == "random"


class Falsifier:
    """Searches one scenario for victim failures against one adversary."""

    def __init__(self, spec: ScenarioSpec, *, victim: str, adversary: str,
                 default_seed: int = 0) -> None:
        from advtest.harness.runner import RunSpec, load_run_policies

        self.spec = spec
        self.victim = victim
        self.adversary = adversary
        self.default_seed = default_seed
        self.policies = load_run_policies(RunSpec("<falsify>", victim, adversary, 1, 0))
        self.played = 0

    def play(self, fixed: ScenarioSpec, run_seed: int) -> EpisodeRecord:
        """Episode 0 of the one-episode run of ``fixed`` seeded ``run_seed``.

        This is ``advtest.harness.runner.play_episodes`` on a spec held in memory, exactly what
        ``advtest run FILE --episodes 1 --seed run_seed`` plays once ``fixed`` is written.
        """
        from advtest.harness import runner

        spec = runner.RunSpec("<falsify>", self.victim, self.adversary, 1, run_seed)
        data = runner.play_episodes(spec, fixed, self.policies, 0)[0]
        self.played += 1
        return EpisodeRecord.from_dict(data)

    def search(self, *, max_examples: int, seed: int) -> list[FailingCase]:
        """Run the Hypothesis search; one minimal case per kind of failure found."""
        seeds: st.SearchStrategy[int]
        if _random_acting(self.adversary) or _random_acting(self.victim):
            seeds = st.integers(0, MAX_RUN_SEED)
        else:
            seeds = st.just(self.default_seed)
        last: dict[str, FailingCase] = {}

        @hypothesis_seed(seed)
        @settings(max_examples=max_examples, database=None, deadline=None, derandomize=False,
                  print_blob=False, report_multiple_bugs=True,
                  phases=(Phase.generate, Phase.target, Phase.shrink),
                  suppress_health_check=list(HealthCheck))
        @given(fixed=fixed_scenarios(self.spec), run_seed=seeds)
        def victim_parks(fixed: ScenarioSpec, run_seed: int) -> None:
            record = self.play(fixed, run_seed)
            target(float(record.position_error_m), label="final position error (m)")
            if record.min_distance_av_m is not None:
                target(-float(record.min_distance_av_m), label="-min A-V distance (m)")
            if not record.success:
                last[record.termination] = FailingCase(fixed, run_seed, record)
                raise _KINDS.get(record.termination, _Failure)(record.termination)

        try:
            victim_parks()
        except Exception as exc:  # noqa: BLE001 - one or several (ExceptionGroup) failures
            if not _only_failures(exc):
                raise
        return [last[k] for k in sorted(last)]


def _only_failures(exc: BaseException) -> bool:
    if isinstance(exc, _Failure):
        return True
    inner: Sequence[BaseException] = getattr(exc, "exceptions", None) or ()
    return bool(inner) and all(_only_failures(e) for e in inner)


# --------------------------------------------------------------------------- output


def replay_run_command(path: Path, *, victim: str, adversary: str, run_seed: int) -> str:
    """The ``advtest run`` command that plays a written case."""
    return (f"advtest run {shlex.quote(str(path))} --victim {shlex.quote(victim)} "
            f"--adversary {shlex.quote(adversary)} --episodes 1 --seed {run_seed}")


def write_case(case: FailingCase, out: Path, k: int, *, source: str, victim: str,
               adversary: str) -> Path:
    """Write a failing case's fixed scenario to ``out`` (validated by reloading it)."""
    from advtest.scenario.dump import dump_scenario
    from advtest.scenario.loader import load_scenario

    name = f"{case.spec.name[:48]}-falsified-{k}"
    r = case.record
    description = (f"Minimal failing case found by advtest falsify in {source}: "
                   f"{r.termination} after {r.steps} steps (victim {victim}, adversary "
                   f"{adversary}, --seed {case.run_seed}).")
    fixed = case.spec.model_copy(update={"name": name, "description": description})
    path = out / f"{name}.yaml"
    command = replay_run_command(path, victim=victim, adversary=adversary,
                                 run_seed=case.run_seed)
    header = (f"# Found by advtest falsify; no distributions left. Replay:\n#   {command}\n")
    path.write_text(header + dump_scenario(ScenarioSpec.model_validate(
        fixed.model_dump(mode="json", exclude_none=True))), encoding="utf-8")
    load_scenario(path)  # raises a located ScenarioError if the file were invalid
    case.spec, case.path = fixed, path
    return path


def confirm_case(case: FailingCase, *, victim: str, adversary: str) -> EpisodeRecord:
    """Replay a written case with the runner (a one-episode run of the file)."""
    import tempfile

    from advtest.harness.runner import RunSpec, execute

    assert case.path is not None
    with tempfile.TemporaryDirectory(prefix="advtest-falsify-") as tmp:
        outcome = execute(RunSpec(str(case.path), victim, adversary, 1, case.run_seed),
                          Path(tmp), progress=False)
    replayed = outcome.records[0]
    case.reproduced = (not replayed.success
                       and replayed.termination == case.record.termination
                       and replayed.steps == case.record.steps
                       and math.isclose(replayed.position_error_m, case.record.position_error_m,
                                        abs_tol=1e-9))
    return replayed


def falsify_command(scenario: str, *, adversary: str, victim: str, max_examples: int,
                    seed: int, out: Path) -> int:
    """``advtest falsify``: search, write, validate and replay minimal failing cases.

    Returns:
        0 when the search ran (whether or not it found failures) and every written case
        reproduced; 1 when a written case did not reproduce (a determinism bug).
    """
    from advtest.paths import resolve_scenario
    from advtest.scenario.loader import load_scenario

    path = resolve_scenario(scenario)
    spec = load_scenario(path)
    falsifier = Falsifier(spec, victim=victim, adversary=adversary, default_seed=seed)
    cases = falsifier.search(max_examples=max_examples, seed=seed)
    print(f"advtest falsify: {falsifier.played} episodes of {path} (victim {victim}, adversary "
          f"{adversary}, {max_examples} examples, seed {seed}): "
          f"{len(cases)} minimal failing case(s)")
    if not cases:
        return 0
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    status = 0
    for k, case in enumerate(cases):
        written = write_case(case, out, k, source=str(path), victim=victim, adversary=adversary)
        replayed = confirm_case(case, victim=victim, adversary=adversary)
        verdict = "reproduced" if case.reproduced else (
            f"DID NOT REPRODUCE (replay: {replayed.termination}, {replayed.steps} steps)")
        print(f"  {case.record.termination} after {case.record.steps} steps, {verdict}: "
              f"{written}\n    {replay_run_command(written, victim=victim, adversary=adversary, run_seed=case.run_seed)}")  # noqa: E501
        if not case.reproduced:
            status = 1
    if status:
        print("advtest falsify: a case did not reproduce; please report it", file=sys.stderr)
    return status
