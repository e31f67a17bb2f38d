"""``advtest falsify``: search a scenario's distributions for episodes where the victim fails.

The search is a Hypothesis test over the scenario's *free parameters*: every ``uniform``,
``randint`` and ``choice`` of the spec (lot sizes, target index and alignment, adversary offset
and facing, victim start ...), the placement and facing of randomly placed environment cars,
and, when the adversary or the victim acts at random, the run seed. Each example is turned into
a *fixed* scenario (no distribution left, see :func:`advtest.scenario.fix_layout_spec`) and
played as exactly the one-episode run ``advtest run FILE --episodes 1 --seed S`` would play
(episode seed ``episode_seed(S, 0)``, the same per-episode adversary RNG), so what the search
finds reproduces. ``hypothesis.target`` steers toward large final position errors and small
adversary-victim distances; Hypothesis then shrinks each *failure mode* to a minimal example
(:func:`failure_mode`: the termination, victim collision, timeout or policy fault; what the
victim hit; the target alignment), each mode raising its own exception class so that several
distinct failures of one kind are kept apart.

For every minimal failing case the fixed scenario is written to ``OUT/<name>-falsified-<k>.yaml``,
validated, replayed with the runner to confirm the failure, and its replay command printed,
with its *deciding parameters* (:meth:`Falsifier.deciding_parameters`): the free parameters
whose change alone, to a passing neighbour's value or across the parameter's range, makes the
victim park. ``--fail-on-found`` makes the command exit ``EXIT_FOUND`` (3) when it found a
failure, for CI gates; by default it exits 0 whether or not it found any. The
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, Phase, given, reject, settings, target
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

from advtest.harness.fixed import FixedEpisodes
from advtest.harness.records import EpisodeRecord
from advtest.scenario.free import (
    FreeParameter,
    Infeasible,
    assign,
    fixed_spec,
    free_parameters,
    place_environment,
    spec_search_data,
)
from advtest.scenario.spec import ScenarioSpec

#: Largest run seed the search draws (when a seed matters at all).
MAX_RUN_SEED = 1_000_000
#: ``advtest falsify --fail-on-found`` exits with this when it found failures.
EXIT_FOUND = 3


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
        deciding: The single parameter changes that make it pass (after
            ``Falsifier.deciding_parameters``).
    """

    spec: ScenarioSpec
    run_seed: int
    record: EpisodeRecord
    path: Path | None = None
    reproduced: bool = False
    deciding: list[DecidingChange] = field(default_factory=list)

    @property
    def mode(self) -> str:
        """Its failure mode (:func:`failure_mode`)."""
        return failure_mode(self.record)


# --------------------------------------------------------------------------- free parameters


def _strategy_of(dist: dict[str, Any]) -> st.SearchStrategy[Any]:
    ((kind, args),) = dist.items()
    if kind == "uniform":
        return st.floats(float(args[0]), float(args[1]), allow_nan=False, allow_infinity=False)
    if kind == "randint":
        return st.integers(int(args[0]), int(args[1]))
    return st.sampled_from(list(args))


class _HypothesisDrawer:
    """Draws the environment placement with Hypothesis (so it shrinks with the rest)."""

    def __init__(self, draw: Any) -> None:
        self.draw = draw

    def value(self, distribution: dict[str, Any]) -> Any:
        return self.draw(_strategy_of(distribution))

    def subset(self, values: list[int], size: int) -> list[int]:
        return list(self.draw(st.lists(st.sampled_from(values), unique=True, min_size=size,
                                       max_size=size)))


def fixed_scenarios(spec: ScenarioSpec) -> st.SearchStrategy[ScenarioSpec]:
    """Fixed scenarios within ``spec``'s distributions (its ``expect`` section dropped)."""
    from advtest.scenario.errors import ScenarioError

    base = spec_search_data(spec)
    parameters = free_parameters(base)

    @st.composite
    def draws(draw: Any) -> ScenarioSpec:
        data = assign(base, parameters, [draw(_strategy_of({p.kind: list(p.args)}))
                                         for p in parameters])
        try:
            place_environment(data, _HypothesisDrawer(draw))
            return fixed_spec(data)
        except (ScenarioError, Infeasible):
            reject()
            raise  # unreachable: reject() raises

    return draws()


# --------------------------------------------------------------------------- search


def _random_acting(kind: str) -> bool:
    return kind == "random"


def failure_mode(record: EpisodeRecord) -> str:
    """The failure mode of an episode the victim did not park in.

    The termination (``victim_collision``, ``timeout``, ``policy_fault``), what the victim hit
    first for a collision, and the target alignment, e.g. ``victim_collision-wall-rear``.
    """
    parts = [record.termination]
    if record.termination == "victim_collision":
        parts.append(record.victim_hit or record.victim_impact_with or "unknown")
    parts.append(record.alignment)
    return "-".join(str(p) for p in parts)


_MODE_CLASSES: dict[str, type[_Failure]] = {}


def _mode_exception(record: EpisodeRecord) -> _Failure:
    # Hypothesis tells failures apart by exception type (and raising line): one class per mode
    # makes it shrink each mode on its own.
    mode = failure_mode(record)
    cls = _MODE_CLASSES.get(mode)
    if cls is None:
        base = _KINDS.get(record.termination, _Failure)
        cls = _MODE_CLASSES[mode] = type(f"Failure[{mode}]", (base,), {})
    return cls(mode)


class Falsifier:
    """Searches one scenario for victim failures against one adversary.

    Attributes:
        passing: ``(fixed scenario, run seed)`` of the episodes the victim parked in.
    """

    def __init__(self, spec: ScenarioSpec, *, victim: str, adversary: str,
                 default_seed: int = 0) -> None:
        self.spec = spec
        self.victim = victim
        self.adversary = adversary
        self.default_seed = default_seed
        self.episodes = FixedEpisodes(victim=victim, adversary=adversary, label="<falsify>")
        self.passing: list[tuple[ScenarioSpec, int]] = []

    @property
    def played(self) -> int:
        """Episodes played so far."""
        return self.episodes.played

    def play(self, fixed: ScenarioSpec, run_seed: int) -> EpisodeRecord:
        """Episode 0 of the one-episode run of ``fixed`` seeded ``run_seed``.

        Exactly what ``advtest run FILE --episodes 1 --seed run_seed`` plays once ``fixed`` is
        written.
        """
        return self.episodes.play(fixed, run_seed)

    def search(self, *, max_examples: int, seed: int) -> list[FailingCase]:
        """Run the Hypothesis search; one minimal case per failure mode found.

        Modes are :func:`failure_mode`; Hypothesis shrinks each on its own. Cases come sorted
        by mode.
        """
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
                # Hypothesis replays each shrunk failure last: this keeps the minimal one.
                last[failure_mode(record)] = FailingCase(fixed, run_seed, record)
                raise _mode_exception(record)
            self.passing.append((fixed, run_seed))

        try:
            victim_parks()
        except Exception as exc:  # noqa: BLE001 - one or several (ExceptionGroup) failures
            if not _only_failures(exc):
                raise
        return [last[k] for k in sorted(last)]

    def deciding_parameters(self, case: FailingCase) -> list[DecidingChange]:
        """The single free-parameter changes that make a failing case pass.

        For every free parameter of the scenario, the case is replayed (same run seed, the
        same parked cars where they still fit) with that one parameter moved to the value of
        the nearest passing example of the search, and, if that does not flip it, to the
        parameter's other values (``choice``/``randint``, at most four) or to its range's
        ends and middle (``uniform``). A change is *deciding* when the victim then parks.
        """
        from advtest.scenario.errors import ScenarioError

        base = spec_search_data(self.spec)
        parameters = free_parameters(base)
        if not parameters:
            return []
        failing = spec_search_data(case.spec)
        values = values_at(failing, parameters)
        neighbour = self._nearest_passing(parameters, values)
        trials: list[tuple[int, Any]] = []
        for i, parameter in enumerate(parameters):
            candidates = [] if neighbour is None else [neighbour[i]]
            candidates += _alternatives(parameter)
            seen = {_key(values[i])}
            for value in candidates:
                if _key(value) not in seen:
                    seen.add(_key(value))
                    trials.append((i, value))
        playable: list[tuple[int, Any, ScenarioSpec]] = []
        for i, value in trials:
            changed = list(values)
            changed[i] = value
            data = assign(base, parameters, changed)
            try:
                place_environment(data, _ReplayDrawer(failing))
                playable.append((i, value, fixed_spec(data)))
            except (ScenarioError, Infeasible):
                continue  # the change leaves the scenario's support (a car off the row)
        records = self.episodes.play_many([(fixed, case.run_seed) for *_, fixed in playable])
        decided: dict[int, DecidingChange] = {}
        for (i, value, _), record in zip(playable, records, strict=True):
            if record.success and i not in decided:
                decided[i] = DecidingChange(parameters[i].name, values[i], value)
        case.deciding = [decided[i] for i in sorted(decided)]
        return case.deciding

    def _nearest_passing(self, parameters: list[FreeParameter],
                         values: list[Any]) -> list[Any] | None:
        best: tuple[float, list[Any]] | None = None
        for fixed, _ in self.passing:
            other = values_at(spec_search_data(fixed), parameters)
            distance = sum(_distance(p, a, b) for p, a, b in zip(parameters, values, other,
                                                                   strict=True))
            if best is None or distance < best[0]:
                best = (distance, other)
        return None if best is None else best[1]


@dataclass(frozen=True)
class DecidingChange:
    """A single parameter change that turns a failing case into a passing one."""

    parameter: str
    failing_value: Any
    passing_value: Any

    def describe(self) -> str:
        """``name: failing -> passing``."""
        return f"{self.parameter}: {_show(self.failing_value)} -> {_show(self.passing_value)}"


def _show(value: Any) -> str:
    return str(round(value, 3)) if isinstance(value, float) else str(value)


def _key(value: Any) -> Any:
    return round(value, 9) if isinstance(value, float) else value


def _alternatives(parameter: FreeParameter) -> list[Any]:
    if parameter.kind == "uniform":
        lo, hi = float(parameter.args[0]), float(parameter.args[1])
        return [lo, (lo + hi) / 2.0, hi]
    return list(parameter.values)[:4]


def _distance(parameter: FreeParameter, a: Any, b: Any) -> float:
    """Distance of two values of a parameter: range-scaled for ``uniform``, else 0 or 1."""
    if parameter.kind == "uniform":
        span = float(parameter.args[1]) - float(parameter.args[0])
        return abs(float(a) - float(b)) / span if span > 0 else 0.0
    return 0.0 if a == b else 1.0


def values_at(data: dict[str, Any], parameters: Sequence[FreeParameter]) -> list[Any]:
    """The value at each parameter's path in the data of a fixed spec."""
    values = []
    for parameter in parameters:
        if parameter.path == ("environment_vehicles", "count"):
            # A fixed spec lists its parked cars instead.
            values.append(len(data["environment_vehicles"]["slots"]))
            continue
        node: Any = data
        for key in parameter.path:
            node = node[key]
        values.append(node)
    return values


class _ReplayDrawer:
    """Places the parked cars of a failing case again, where they still fit."""

    def __init__(self, failing: dict[str, Any]) -> None:
        slots = (failing.get("environment_vehicles") or {}).get("slots") or []
        self.offsets = [int(s["offset"]) for s in slots]
        self.facings = [s.get("facing") or "in" for s in slots]

    def value(self, distribution: dict[str, Any]) -> Any:
        # Facings in slot order; a car more than the case had faces as the first choice.
        if self.facings:
            return self.facings.pop(0)
        ((_, args),) = distribution.items()
        return args[0]

    def subset(self, values: list[int], size: int) -> list[int]:
        kept = [o for o in self.offsets if o in values][:size]
        rest = sorted((o for o in values if o not in kept), key=lambda o: (abs(o), o))
        return kept + rest[:size - len(kept)]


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
    header = (f"# Found by advtest falsify (mode {case.mode}); no distributions left. Replay:\n"
              f"#   {command}\n")
    if case.deciding:
        header += "# Deciding parameters (each change alone makes the victim park):\n" + "".join(
            f"#   {change.describe()}\n" for change in case.deciding)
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
                    seed: int, out: Path, fail_on_found: bool = False) -> int:
    """``advtest falsify``: search, write, validate and replay minimal failing cases.

    Each distinct failure mode gets its own minimal case, written to ``OUT``, replayed, and
    explained by its deciding parameters.

    Returns:
        1 when a written case did not reproduce (a determinism bug); else ``EXIT_FOUND`` (3)
        when ``fail_on_found`` and a failure was found; else 0.
    """
    from advtest.paths import resolve_scenario
    from advtest.scenario.loader import load_scenario

    path = resolve_scenario(scenario)
    spec = load_scenario(path)
    falsifier = Falsifier(spec, victim=victim, adversary=adversary, default_seed=seed)
    cases = falsifier.search(max_examples=max_examples, seed=seed)
    searched = falsifier.played
    print(f"advtest falsify: {searched} episodes of {path} (victim {victim}, adversary "
          f"{adversary}, {max_examples} examples, seed {seed}): "
          f"{len(cases)} minimal failing case(s)")
    if not cases:
        return 0
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    status = 0
    for k, case in enumerate(cases):
        falsifier.deciding_parameters(case)
        written = write_case(case, out, k, source=str(path), victim=victim, adversary=adversary)
        replayed = confirm_case(case, victim=victim, adversary=adversary)
        verdict = "reproduced" if case.reproduced else (
            f"DID NOT REPRODUCE (replay: {replayed.termination}, {replayed.steps} steps)")
        deciding = ("; ".join(c.describe() for c in case.deciding)
                    or "none (no single parameter change makes it pass)")
        print(f"  [{case.mode}] {case.record.termination} after {case.record.steps} steps, "
              f"{verdict}: {written}\n    deciding: {deciding}\n"
              f"    {replay_run_command(written, victim=victim, adversary=adversary, run_seed=case.run_seed)}")  # noqa: E501
        if not case.reproduced:
            status = 1
    print(f"  ({falsifier.played - searched} more episodes to find the deciding parameters)")
    if status:
        print("advtest falsify: a case did not reproduce; please report it", file=sys.stderr)
        return status
    return EXIT_FOUND if fail_on_found else 0
