"""``advtest search-bench``: corner-case search methods on one scenario, victim and budget.

Every method gets the same budget of ``budget`` simulated episodes per seed, on the same
scenario and victim, and each is repeated over ``seeds`` seeds (``0 .. seeds - 1``):

- ``random``: plain random sampling of the scenario's own distributions, exactly the episodes
  of ``advtest run SCENARIO --episodes BUDGET --seed S`` (adversary ``--adversary``, default
  ``none``).
- ``falsify``: ``advtest falsify``'s Hypothesis search (:class:`advtest.falsify.Falsifier`,
  ``target`` on the final position error and the adversary-victim distance, shrinking each
  failure mode), restarted with a fresh Hypothesis seed whenever it ends before the budget is
  spent, and stopped at the budget's last episode.
- ``cma-es``: CMA-ES (the ``cma`` package, optional extra ``search``) over the scenario's free
  parameters (:mod:`advtest.scenario.free`) mapped to the unit cube (a ``uniform`` linearly, a
  ``randint``/``choice`` by equal bins), maximising ``advtest estimate``'s failure score
  (:func:`advtest.estimate.failure_score`: 1 for a failure, below 1 for how nearly a success
  failed), restarted (new CMA seed) when it stops early. Left out, with a note, when ``cma``
  is not installed.
- ``cross-entropy``: the cross-entropy proposal adaptation of ``advtest estimate``
  (:func:`advtest.estimate.cross_entropy_estimate`) used as a search: every CE stage's episodes
  and the final stage's count.
- ``verifai-halton``, ``verifai-ce``, ``verifai-sa`` and ``verifai-bo``: the samplers of the peer
  tool VerifAI (the ``verifai`` package, optional extra ``verifai``; Halton, cross-entropy,
  simulated annealing and Bayesian optimisation, the last needing GPyOpt too) over a VerifAI
  ``FeatureSpace`` built from the free parameters (a ``Box`` per ``uniform``, a ``DiscreteBox``
  of value indices per ``randint``/``choice``), fed back the robustness ``-1`` for a failure and
  ``1 - score`` for a success (:func:`verifai_robustness`), one episode at a time as VerifAI's
  own falsifier does (Halton, which takes no feedback, in one batch). Left out, with a note,
  when ``verifai`` (or GPyOpt) is not installed. ``verifai-bo`` refits a Gaussian process per
  episode and is not in the default method list (:data:`DEFAULT_METHODS`).
- ``zero-sum`` and ``safe``: the shipped learned adversaries, ``BUDGET`` episodes of ``advtest
  run SCENARIO --adversary KIND``, their *training* counted in the budget: the policy's
  ``env_steps`` in ``policies/MANIFEST.yaml`` (plus those of the policy it was initialised
  from, ``init``) divided by the mean episode length in control steps of its own episodes in
  this benchmark (per seed), and its training ``wall_time_s`` counted as CPU time (the
  training runs in one process with a batched vector environment).

The figures of a method and seed (:func:`method_figures`): failures (episodes the victim did
not park in) per 1,000 episodes of the cost, failures per CPU-minute (``time.process_time``
of this process, which plays every episode itself: no worker processes), distinct failure
modes (``advtest falsify``'s :func:`~advtest.falsify.failure_mode` names) and failure causes
(the report's taxonomy, :func:`advtest.report.analysis.episode_facts`), the episode of the
first failure, and the realism of the failures: the share with an adversary collision with a
wall or a parked car (:func:`advtest.metric_registry.collisions_env`) and the victim's mean
impact speed. Across seeds each figure has its mean, min-max and Student t 95% interval
(:func:`advtest.stats.mean_interval`). Deterministic by seed for a given advtest version (see
``advtest falsify`` for Hypothesis's caveat).
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from advtest.falsify import Falsifier, failure_mode
from advtest.harness.records import EpisodeRecord
from advtest.scenario.free import FreeParameter, free_parameters, spec_search_data
from advtest.scenario.spec import ScenarioSpec

#: VerifAI's samplers: method name -> the ``FeatureSampler`` factory that makes it.
VERIFAI_SAMPLERS: dict[str, str] = {
    "verifai-halton": "haltonSamplerFor", "verifai-ce": "crossEntropySamplerFor",
    "verifai-sa": "simulatedAnnealingSamplerFor", "verifai-bo": "bayesianOptimizationSamplerFor"}
LEARNED: tuple[str, ...] = ("zero-sum", "safe")
#: Methods that search with ``--adversary`` (the others are the learned adversaries).
SEARCH_METHODS: tuple[str, ...] = ("random", "falsify", "cma-es", "cross-entropy",
                                   *VERIFAI_SAMPLERS)
#: The methods, in table order.
METHODS: tuple[str, ...] = (*SEARCH_METHODS, *LEARNED)
#: What runs without ``--methods``: every method but ``verifai-bo``, whose Gaussian-process
#: refit per episode costs far more CPU than the episodes it chooses.
DEFAULT_METHODS: tuple[str, ...] = tuple(m for m in METHODS if m != "verifai-bo")
#: The optional extra that brings a method's package (a method without one always runs).
METHOD_EXTRAS: dict[str, str] = {"cma-es": "search", **dict.fromkeys(VERIFAI_SAMPLERS,
                                                                     "verifai")}
#: Cross-entropy stages at most (fewer for a budget too small for two episodes a stage).
CE_STAGES = 5


@dataclass
class MethodRun:
    """What one method did with one seed.

    Attributes:
        method: A :data:`METHODS` name.
        seed: The benchmark seed.
        records: The episodes it played, in play order.
        cpu_s: CPU seconds of this process while it ran (policy loading included).
        wall_s: Wall seconds.
        training_episodes: Episodes charged for training (learned adversaries).
        training_cpu_s: CPU seconds charged for training.
        notes: How the cost was counted, restarts ...
    """

    method: str
    seed: int
    records: list[EpisodeRecord]
    cpu_s: float
    wall_s: float
    training_episodes: float = 0.0
    training_cpu_s: float = 0.0
    notes: dict[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------- the methods


def _free(spec: ScenarioSpec) -> list[FreeParameter]:
    parameters = free_parameters(spec_search_data(spec))
    if not parameters:
        raise ValueError(f"{spec.name} has no free parameters (no uniform, randint or choice): "
                         f"there is nothing to search")
    return parameters


def search_random(spec: ScenarioSpec, path: str, *, victim: str, adversary: str, budget: int,
                  seed: int) -> list[EpisodeRecord]:
    """The episodes of ``advtest run PATH --episodes BUDGET --seed SEED``."""
    from advtest.harness.runner import RunSpec, load_run_policies, play_cases

    run = RunSpec(path, victim, adversary, budget, seed)
    played = play_cases([(run, spec, i) for i in range(budget)], load_run_policies(run))
    return [EpisodeRecord.from_dict(data) for data in played]


class _BudgetSpent(BaseException):
    """Raised through Hypothesis (which lets non-``Exception`` errors pass) at the budget."""


class _BudgetedFalsifier(Falsifier):
    """A falsifier that keeps every record and refuses to play past its budget."""

    def __init__(self, spec: ScenarioSpec, *, budget: int, **kwargs: Any) -> None:
        super().__init__(spec, **kwargs)
        self.budget = budget
        self.records: list[EpisodeRecord] = []

    def play(self, fixed: ScenarioSpec, run_seed: int) -> EpisodeRecord:
        if self.played >= self.budget:
            raise _BudgetSpent
        record = super().play(fixed, run_seed)
        self.records.append(record)
        return record


def search_falsify(spec: ScenarioSpec, *, victim: str, adversary: str, budget: int,
                   seed: int) -> tuple[list[EpisodeRecord], dict[str, Any]]:
    """``advtest falsify``'s search, restarted until ``budget`` episodes are played."""
    falsifier = _BudgetedFalsifier(spec, budget=budget, victim=victim, adversary=adversary,
                                   default_seed=seed)
    restarts = 0
    while falsifier.played < budget:
        before = falsifier.played
        try:
            falsifier.search(max_examples=budget - before, seed=seed * 1000 + restarts)
        except _BudgetSpent:
            break
        restarts += 1
        if falsifier.played == before:
            break  # nothing left to explore (a tiny discrete space)
    return falsifier.records, {"restarts": restarts}


def unit_rows(parameters: Sequence[FreeParameter], unit: np.ndarray) -> np.ndarray:
    """Rows of :func:`advtest.estimate.decode` from points of the unit cube.

    A ``uniform`` maps linearly onto its range, a ``randint``/``choice`` of ``k`` values onto
    ``k`` equal bins (the row holds the value's index).
    """
    unit = np.clip(np.atleast_2d(np.asarray(unit, float))[:, :len(parameters)], 0.0, 1.0)
    columns = []
    for j, parameter in enumerate(parameters):
        if parameter.kind == "uniform":
            lo, hi = float(parameter.args[0]), float(parameter.args[1])
            columns.append(lo + unit[:, j] * (hi - lo))
        else:
            k = len(parameter.values)
            columns.append(np.minimum(np.floor(unit[:, j] * k), k - 1))
    return np.column_stack(columns)


def search_cma(spec: ScenarioSpec, *, victim: str, adversary: str, budget: int,
               seed: int) -> tuple[list[EpisodeRecord], dict[str, Any]]:
    """CMA-ES over the unit cube of the free parameters, maximising the failure score.

    Raises:
        ImportError: ``cma`` is not installed (``pip install 'advtest[search]'``).
    """
    import cma

    from advtest.estimate import ScenarioEvaluator

    parameters = _free(spec)
    evaluator = ScenarioEvaluator(spec, parameters, victim=victim, adversary=adversary,
                                  seed=seed)
    dim = max(2, len(parameters))  # cma does not do 1-D: a dummy coordinate then
    generation = restarts = 0
    while len(evaluator.records) < budget:
        es = cma.CMAEvolutionStrategy([0.5] * dim, 0.3, {
            "bounds": [0.0, 1.0], "seed": seed * 1000 + restarts + 1, "verbose": -9})
        while not es.stop() and len(evaluator.records) < budget:
            points = es.ask()
            n = min(len(points), budget - len(evaluator.records))
            scores, _ = evaluator(unit_rows(parameters, np.asarray(points[:n])), generation)
            generation += 1
            if n < len(points):
                break  # the budget ends within this generation
            es.tell(points, [-float(s) for s in scores])
        restarts += 1
    return evaluator.records, {"restarts": restarts - 1, "generations": generation}


def ce_stages(budget: int) -> int:
    """CE stages for a budget: up to :data:`CE_STAGES`, each of at least two episodes."""
    return max(1, min(CE_STAGES, budget // 4 - 1))


def search_ce(spec: ScenarioSpec, *, victim: str, adversary: str, budget: int,
              seed: int) -> tuple[list[EpisodeRecord], dict[str, Any]]:
    """``advtest estimate``'s cross-entropy stages as a search; every episode counts."""
    from advtest.estimate import ScenarioEvaluator, cross_entropy_estimate, nominal_factors

    parameters = _free(spec)
    evaluator = ScenarioEvaluator(spec, parameters, victim=victim, adversary=adversary,
                                  seed=seed)
    stages = ce_stages(budget)
    cross_entropy_estimate(evaluator, nominal_factors(parameters), episodes=budget, seed=seed,
                           stages=stages, ce_share=stages / (stages + 1))
    return evaluator.records, {"stages": stages}


def verifai_space(parameters: Sequence[FreeParameter]) -> Any:
    """A VerifAI ``FeatureSpace`` with one feature ``xNN`` per free parameter, in order.

    A ``uniform`` is a ``Box`` on its range, a ``randint``/``choice`` of ``k`` values a
    ``DiscreteBox`` on the value indices ``0 .. k-1`` (the rows of
    :func:`advtest.estimate.decode`).
    """
    from verifai.features import Box, DiscreteBox, Feature, FeatureSpace

    features = {}
    for j, parameter in enumerate(parameters):
        if parameter.kind == "uniform":
            domain = Box((float(parameter.args[0]), float(parameter.args[1])))
        else:
            domain = DiscreteBox((0, len(parameter.values) - 1))
        features[f"x{j:02d}"] = Feature(domain)
    return FeatureSpace(features)


def verifai_robustness(score: float, failed: bool) -> float:
    """VerifAI's feedback ``rho``: negative for a counterexample (a failure), as VerifAI reads it.

    ``-1`` for a failure, ``1 - score`` (in ``(0, 1]``) for a success, so that VerifAI's
    minimisers (annealing, Bayesian optimisation) also climb toward near misses.
    """
    return -1.0 if failed else 1.0 - float(score)


def verifai_sampler(method: str, space: Any, *, budget: int, seed: int) -> Any:
    """The VerifAI ``FeatureSampler`` of a :data:`VERIFAI_SAMPLERS` method.

    Parameters are VerifAI's defaults except: Halton starts at index ``seed * budget`` (each
    seed its own stretch of the sequence); annealing starts at temperature 1 with proposal
    width decay 0.9 and enough epochs never to end within the budget (VerifAI 2.2.0's annealer
    raises ``NameError`` instead of ``TerminationException`` when its epochs run out).

    Raises:
        ImportError: ``verifai`` (or, for ``verifai-bo``, ``GPyOpt``) is not installed.
    """
    from dotmap import DotMap
    from verifai.samplers import FeatureSampler

    make = getattr(FeatureSampler, VERIFAI_SAMPLERS[method])
    if method == "verifai-halton":
        return make(space, DotMap(sample_index=seed * budget, bases_skipped=0))
    if method == "verifai-sa":
        return make(space, DotMap(T=1.0, decay_rate=0.9, iterations=100, num_epoch=budget + 1))
    if method == "verifai-bo":
        import GPyOpt  # noqa: F401  (VerifAI raises RuntimeError without it, at the first use)
    return make(space)


def search_verifai(spec: ScenarioSpec, *, victim: str, adversary: str, budget: int, seed: int,
                   method: str) -> tuple[list[EpisodeRecord], dict[str, Any]]:
    """One of VerifAI's samplers over the free parameters, fed back each episode's robustness.

    VerifAI draws from the global ``numpy.random`` and ``random`` streams: both are seeded with
    ``seed`` here and restored afterwards.

    Raises:
        ImportError: ``verifai`` is not installed (``pip install 'advtest[verifai]'``).
    """
    from advtest.estimate import ScenarioEvaluator

    parameters = _free(spec)
    space = verifai_space(parameters)
    names = [name for name, _ in space.namedFeatures]
    evaluator = ScenarioEvaluator(spec, parameters, victim=victim, adversary=adversary,
                                  seed=seed)
    # Halton takes no feedback: drawing the whole budget first draws the same points.
    batch = budget if method == "verifai-halton" else 1
    saved = np.random.get_state(), random.getstate()
    np.random.seed(seed)
    random.seed(seed)
    try:
        sampler = verifai_sampler(method, space, budget=budget, seed=seed)
        call = 0
        while len(evaluator.records) < budget:
            drawn = [sampler.getSample()
                     for _ in range(min(batch, budget - len(evaluator.records)))]
            rows = np.array([[float(getattr(point, name)[0]) for name in names]
                             for point, _ in drawn])
            scores, failed = evaluator(rows, call)
            call += 1
            for (point, info), score, fail in zip(drawn, scores, failed, strict=True):
                sampler.update(point, info, verifai_robustness(score, bool(fail)))
    finally:
        np.random.set_state(saved[0])
        random.setstate(saved[1])
    import verifai

    version = getattr(verifai, "__version__", None)
    if version is None:
        from importlib.metadata import version as dist_version
        version = dist_version("verifai")
    return evaluator.records, {"verifai": version, "sampler": VERIFAI_SAMPLERS[method]}


def training_cost(kind: str) -> dict[str, Any]:
    """A shipped adversary's training from ``policies/MANIFEST.yaml``, ``init`` chain included.

    Returns:
        ``{"env_steps", "wall_time_s", "policies"}`` summed over the policy and the policies it
        was initialised from.

    Raises:
        ValueError: The manifest has no entry for the policy.
    """
    from advtest.agents.policies import SHIPPED_NAMES, read_manifest

    manifest = read_manifest()
    name: str | None = SHIPPED_NAMES[kind]
    steps, wall, chain = 0, 0.0, []
    while name:
        entry = manifest.get(name)
        if entry is None:
            raise ValueError(f"policies/MANIFEST.yaml has no entry for {name}: the training "
                             f"cost of the {kind} adversary is unknown")
        steps += int(entry.get("env_steps") or 0)
        wall += float(entry.get("wall_time_s") or 0.0)
        chain.append(name)
        init = entry.get("init")
        name = Path(init).name if init else None
        if name in chain:
            break
    return {"env_steps": steps, "wall_time_s": wall, "policies": chain}


def run_method(method: str, spec: ScenarioSpec, path: str, *, victim: str, adversary: str,
               budget: int, seed: int) -> MethodRun:
    """Run one method with one seed and time it."""
    wall, cpu = time.perf_counter(), time.process_time()
    notes: dict[str, Any] = {}
    if method == "random":
        records = search_random(spec, path, victim=victim, adversary=adversary, budget=budget,
                                seed=seed)
    elif method in LEARNED:
        records = search_random(spec, path, victim=victim, adversary=method, budget=budget,
                                seed=seed)
    else:
        searches: dict[str, Callable[..., tuple[list[EpisodeRecord], dict[str, Any]]]] = {
            "falsify": search_falsify, "cma-es": search_cma, "cross-entropy": search_ce}
        if method in VERIFAI_SAMPLERS:
            records, notes = search_verifai(spec, victim=victim, adversary=adversary,
                                            budget=budget, seed=seed, method=method)
        else:
            records, notes = searches[method](spec, victim=victim, adversary=adversary,
                                              budget=budget, seed=seed)
    run = MethodRun(method, seed, records, time.process_time() - cpu,
                    time.perf_counter() - wall, notes=notes)
    if method in LEARNED:
        cost = training_cost(method)
        mean_steps = float(np.mean([r.steps for r in records]))
        run.training_episodes = cost["env_steps"] / mean_steps
        run.training_cpu_s = cost["wall_time_s"]
        run.notes.update(training_env_steps=cost["env_steps"], mean_episode_steps=mean_steps,
                         training_policies=cost["policies"])
    return run


# --------------------------------------------------------------------------- figures


def method_figures(run: MethodRun) -> dict[str, Any]:
    """The figures of one method and seed (see the module docstring)."""
    from advtest.metric_registry import collisions_env, metric
    from advtest.report.analysis import episode_facts

    failures = [r for r in run.records if not r.success]
    cost = len(run.records) + run.training_episodes
    cpu_min = (run.cpu_s + run.training_cpu_s) / 60.0
    impact = metric("victim_impact_speed_mean_m_s")
    speeds = [v for v in (impact.value(r) for r in failures) if v is not None]
    first = next((k for k, r in enumerate(run.records) if not r.success), None)
    return {
        "episodes_played": len(run.records),
        "training_episodes": round(run.training_episodes, 1),
        "cost_episodes": round(cost, 1),
        "failures": len(failures),
        "failures_per_1000_episodes": 1000.0 * len(failures) / cost if cost else 0.0,
        "cpu_s": round(run.cpu_s, 3),
        "training_cpu_s": run.training_cpu_s,
        "wall_s": round(run.wall_s, 3),
        "failures_per_cpu_minute": len(failures) / cpu_min if cpu_min > 0 else 0.0,
        "modes": sorted({failure_mode(r) for r in failures}),
        "causes": sorted({str(episode_facts(r).cause) for r in failures}),
        "first_failure_episode": first,
        "env_collision_share": (sum(collisions_env(r) > 0 for r in failures) / len(failures)
                                if failures else None),
        "impact_speed_mean_m_s": float(np.mean(speeds)) if speeds else None,
        "notes": run.notes,
    }


def across_seeds(values: Sequence[float | None]) -> dict[str, Any] | None:
    """Mean, min, max and Student t 95% interval of a figure over seeds (Nones dropped)."""
    from advtest.stats import mean_interval

    kept = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not kept:
        return None
    lo, hi = mean_interval(kept)
    return {"mean": float(np.mean(kept)), "min": min(kept), "max": max(kept),
            "t95": [lo, hi], "seeds": len(kept)}


#: Figures summarised across seeds, with their labels in the table.
SUMMARISED: tuple[tuple[str, str], ...] = (
    ("cost_episodes", "episodes (cost)"),
    ("failures_per_1000_episodes", "failures / 1,000 episodes"),
    ("failures_per_cpu_minute", "failures / CPU-minute"),
    ("distinct_modes", "distinct failure modes"),
    ("distinct_causes", "distinct causes"),
    ("first_failure_episode", "first failure (episode; seeds that found one)"),
    ("env_collision_share", "failures with adversary wall/parked-car contact"),
    ("impact_speed_mean_m_s", "victim impact speed (m/s)"),
)


def summarise(per_seed: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One method's figures across its seeds, and the union of its modes and causes."""
    rows = [dict(f, distinct_modes=len(f["modes"]), distinct_causes=len(f["causes"]))
            for f in per_seed]
    summary: dict[str, Any] = {key: across_seeds([r[key] for r in rows])
                               for key, _ in SUMMARISED}
    summary["modes_union"] = sorted({m for f in per_seed for m in f["modes"]})
    summary["causes_union"] = sorted({c for f in per_seed for c in f["causes"]})
    summary["seeds_with_a_failure"] = sum(1 for f in per_seed if f["failures"])
    return summary


def benchmark(spec: ScenarioSpec, path: str, *, victim: str, adversary: str, budget: int,
              seeds: int, methods: Sequence[str] = DEFAULT_METHODS,
              progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every method over seeds ``0 .. seeds - 1``: per-seed figures and their summaries.

    A method that cannot run here (``cma`` or ``verifai`` not installed) is listed under
    ``skipped`` with why.
    """
    out: dict[str, Any] = {"methods": {}, "skipped": {}}
    # One untimed episode per adversary first: the lazy imports (torch, SB3, gymnasium) would
    # otherwise be charged to the first method's CPU time.
    for kind in dict.fromkeys(adversary if m in SEARCH_METHODS else m for m in methods
                              if m in METHODS):
        search_random(spec, path, victim=victim, adversary=kind, budget=1, seed=0)
    for method in methods:
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
        per_seed = []
        try:
            for seed in range(seeds):
                run = run_method(method, spec, path, victim=victim, adversary=adversary,
                                 budget=budget, seed=seed)
                per_seed.append(dict(method_figures(run), seed=seed))
                if progress is not None:
                    progress(f"{method} seed {seed}: {per_seed[-1]['failures']} failures in "
                             f"{len(run.records)} episodes, {run.cpu_s:.1f} CPU s")
        except ImportError as exc:
            extra = METHOD_EXTRAS.get(method)
            if extra is None:
                raise
            out["skipped"][method] = (f"{exc.name or exc} is not installed (pip install "
                                      f"'advtest[{extra}]')")
            continue
        out["methods"][method] = {"per_seed": per_seed, "summary": summarise(per_seed)}
    return out


# --------------------------------------------------------------------------- report


def _cell(stat: dict[str, Any] | None, digits: int = 1) -> str:
    if stat is None:
        return "–"
    if stat["min"] == stat["max"]:
        return f"{stat['mean']:.{digits}f}"
    return f"{stat['mean']:.{digits}f} [{stat['min']:.{digits}f}–{stat['max']:.{digits}f}]"


def report_markdown(results: dict[str, Any]) -> str:
    """The Markdown report: one row per method, mean [min–max] across seeds."""
    setup = results["setup"]
    lines = [
        f"# Corner-case search benchmark: {setup['scenario_name']}", "",
        f"Scenario `{setup['scenario']}`, victim `{setup['victim']}`, search adversary "
        f"`{setup['adversary']}`, {setup['budget']} simulated episodes per method and seed, "
        f"{setup['seeds']} seed(s). Cells: mean [min–max] across seeds. A failure is an "
        f"episode the victim did not park in. CPU time is `time.process_time` of the one "
        f"process that plays every episode (no worker processes). The learned adversaries' "
        f"cost includes their training: `env_steps` of policies/MANIFEST.yaml (with the "
        f"policy it was initialised from) over the mean episode length of its episodes here, "
        f"and its training wall time as CPU time.", "",
        "| method | " + " | ".join(label for _, label in SUMMARISED)
        + " | modes found (all seeds) |",
        "|" + "---|" * (len(SUMMARISED) + 2),
    ]
    digits = {"cost_episodes": 0, "distinct_modes": 1, "distinct_causes": 1,
              "first_failure_episode": 0, "env_collision_share": 2,
              "impact_speed_mean_m_s": 2, "failures_per_cpu_minute": 1}
    for method, entry in results["methods"].items():
        summary = entry["summary"]
        cells = [_cell(summary[key], digits.get(key, 1)) for key, _ in SUMMARISED]
        modes = ", ".join(f"`{m}`" for m in summary["modes_union"]) or "none"
        lines.append(f"| {method} | " + " | ".join(cells) + f" | {modes} |")
    for method, why in results.get("skipped", {}).items():
        lines.append(f"| {method} | skipped: {why} |" + " |" * len(SUMMARISED))
    lines += ["", "Regenerate: `" + results["provenance"]["command"] + "`", ""]
    return "\n".join(lines)


def rate_plot(results: dict[str, Any]) -> str:
    """SVG: each method's failures per episode, mean with the min-max across seeds."""
    from advtest.report.plots import forest_plot

    rows = []
    for method, entry in results["methods"].items():
        stat = entry["summary"]["failures_per_1000_episodes"]
        cost = entry["summary"]["cost_episodes"]
        rows.append((method, stat["mean"] / 1000.0, (stat["min"] / 1000.0, stat["max"] / 1000.0),
                     int(round(cost["mean"]))))
    return forest_plot(rows, title="Failures per episode of cost (min-max across seeds)",
                       axis_label="failures per episode [%]")
