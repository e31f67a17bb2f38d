"""``advtest estimate-validate``: ``advtest estimate``'s importance sampling against plain MC.

Runs the importance-sampling estimate (:func:`advtest.estimate.importance_run`) over seeds
``0 .. R-1`` of one scenario and victim and compares each with a plain Monte Carlo reference:
the pooled ``estimate.json`` files of ``advtest estimate --method mc`` runs (``--reference``,
each checked to be of the same scenario file, victim and adversary, with distinct seeds), which
a large reference is too slow to replay on every validation. Per seed: the estimate, its
interval, whether the interval covers the reference's point estimate, the episodes used (CE
stages and final stage) and the variance reduction against plain MC at the reference's
probability, both of the final stage alone and with the CE stages' episodes counted (episodes
for a 10% relative error). Across seeds: the coverage count, the mean and standard deviation
of the estimates, and the *empirical* variance reduction ``p (1 - p) / (n var)`` from that
spread (``n`` the episodes a seed uses in all), which does not rely on any one run's sample
variance.

Writes ``OUT/estimate.json`` and ``OUT/estimate.md``; ``--publish`` writes them into the
committed ``reports/search`` from a clean checkout, like ``advtest search-bench --publish``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from advtest.commands.family import output_folder
from advtest.estimate import Settings, importance_run, mc_estimate
from advtest.harness.study import command_line, provenance
from advtest.provenance import checkout_relative

PUBLISHED = Path("reports/search")
SCRATCH = Path("runs/estimate-validate")


def load_reference(files: list[Path], *, scenario_sha256: str, victim: str,
                   adversary: str) -> dict[str, Any]:
    """Pool ``advtest estimate --method mc`` summaries into one plain-MC reference.

    Raises:
        ValueError: No file, a file that is not an MC summary of this scenario, victim and
            adversary, or two files of the same seed (the same episodes counted twice).
    """
    if not files:
        raise ValueError("estimate-validate needs at least one --reference (the estimate.json "
                         "of `advtest estimate SCENARIO --method mc`)")
    runs, seeds = [], set()
    for path in files:
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: not a readable estimate.json ({exc})") from None
        if data.get("method") != "mc":
            raise ValueError(f"{path}: not a plain Monte Carlo summary (method "
                             f"{data.get('method')!r}; run advtest estimate --method mc)")
        for key, want in (("scenario_sha256", scenario_sha256), ("victim", victim),
                          ("adversary", adversary)):
            if data.get(key) != want:
                raise ValueError(f"{path}: {key} is {data.get(key)!r}, the validation's is "
                                 f"{want!r}")
        if data["seed"] in seeds:
            raise ValueError(f"{path}: seed {data['seed']} appears twice in --reference")
        seeds.add(data["seed"])
        runs.append({"file": str(path), "seed": data["seed"],
                     "episodes": data["estimate"]["episodes"],
                     "failures": data["estimate"]["failures"]})
    failures = sum(r["failures"] for r in runs)
    episodes = sum(r["episodes"] for r in runs)
    estimate = mc_estimate(failures, episodes)
    return {"runs": sorted(runs, key=lambda r: r["seed"]), "failures": failures,
            "episodes": episodes, "probability": estimate.probability,
            "wilson": list(estimate.interval), "clopper_pearson": list(estimate.clopper_pearson),
            "mc_episodes_for_10pct": estimate.mc_episodes_for_10pct}


def seed_row(summary: dict[str, Any], seed: int, reference: dict[str, Any]) -> dict[str, Any]:
    """One seed's comparison with the reference (see the module docstring)."""
    estimate = summary["estimate"]
    lo, hi = estimate["interval"]
    p = reference["probability"]
    mc_needed = reference["mc_episodes_for_10pct"]
    needed = estimate["episodes_for_10pct"]
    ce = summary["ce_episodes"]
    finite = needed is not None and math.isfinite(needed) and needed > 0
    return {"seed": seed, "probability": estimate["probability"], "interval": [lo, hi],
            "covers_mc": bool(lo <= p <= hi),
            "overlaps_mc_interval": bool(lo <= reference["wilson"][1]
                                         and hi >= reference["wilson"][0]),
            "episodes": summary["ce_episodes"] + summary["final_episodes"],
            "ce_episodes": ce, "final_episodes": summary["final_episodes"],
            "failures_final": estimate["failures"],
            "effective_sample_size": estimate["effective_sample_size"],
            "failure_ess": summary["failure_ess"], "max_share": summary["max_share"],
            "episodes_for_10pct": needed,
            "variance_reduction_final": mc_needed / needed if finite else None,
            "variance_reduction_with_ce": mc_needed / (needed + ce) if finite else None}


def across(rows: list[dict[str, Any]], reference: dict[str, Any]) -> dict[str, Any]:
    """Coverage and the empirical variance reduction across seeds."""
    import numpy as np

    values = np.array([r["probability"] for r in rows])
    p = reference["probability"]
    out: dict[str, Any] = {"seeds": len(rows), "covering": sum(r["covers_mc"] for r in rows),
                           "overlapping": sum(r["overlaps_mc_interval"] for r in rows),
                           "mean": float(values.mean())}
    if len(rows) > 1:
        sd = float(values.std(ddof=1))
        n = float(np.mean([r["episodes"] for r in rows]))
        out.update(sd=sd, mc_sd_same_episodes=math.sqrt(p * (1 - p) / n),
                   empirical_variance_reduction=(p * (1 - p) / n) / (sd * sd) if sd > 0
                   else None)
    reductions = [r["variance_reduction_with_ce"] for r in rows]
    out["variance_reduction_with_ce_min"] = (min(reductions) if None not in reductions
                                             else None)
    return out


def markdown(results: dict[str, Any]) -> str:
    """The table of estimate.md."""
    ref, setup, summ = results["reference"], results["setup"], results["across_seeds"]
    lines = [f"# `advtest estimate` validated against plain Monte Carlo: {setup['scenario']}",
             "",
             f"Victim `{setup['victim']}`, adversary `{setup['adversary']}`, "
             f"{setup['episodes']} episodes per importance-sampling seed (CE stages "
             f"included). Plain MC reference: {ref['failures']}/{ref['episodes']} = "
             f"{100 * ref['probability']:.3f}% (Wilson 95% [{100 * ref['wilson'][0]:.3f}%, "
             f"{100 * ref['wilson'][1]:.3f}%]), {ref['mc_episodes_for_10pct']:.0f} episodes "
             f"for a 10% relative error.", "",
             "| seed | P(failure) | 95% interval | covers MC | episodes (CE + final) | "
             "failure ESS | episodes for 10% (final) | variance reduction (final / with CE) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results["per_seed"]:
        vr = ("–" if r["variance_reduction_final"] is None else
              f"x{r['variance_reduction_final']:.1f} / x{r['variance_reduction_with_ce']:.1f}")
        needed = "–" if r["episodes_for_10pct"] is None else f"{r['episodes_for_10pct']:.0f}"
        lines.append(f"| {r['seed']} | {100 * r['probability']:.3f}% | "
                     f"[{100 * r['interval'][0]:.3f}%, {100 * r['interval'][1]:.3f}%] | "
                     f"{'yes' if r['covers_mc'] else 'no'} | {r['ce_episodes']} + "
                     f"{r['final_episodes']} | {r['failure_ess']:.1f} | {needed} | {vr} |")
    lines += ["", f"Intervals covering the MC estimate: {summ['covering']} of {summ['seeds']}."]
    if summ.get("sd") is not None:
        evr = summ.get("empirical_variance_reduction")
        lines.append(f"Across seeds: mean {100 * summ['mean']:.3f}%, standard deviation "
                     f"{100 * summ['sd']:.3f}% against plain MC's "
                     f"{100 * summ['mc_sd_same_episodes']:.3f}% "
                     f"on as many episodes: empirical variance reduction "
                     f"{'–' if evr is None else f'x{evr:.1f}'} (CE episodes counted).")
    lines += ["", "Regenerate: `" + results["provenance"]["command"] + "`", ""]
    return "\n".join(lines)


def validate_command(scenario: str, *, victim: str, adversary: str, episodes: int, seeds: int,
                     references: list[Path], settings: Settings | None = None,
                     out: Path | None = None, publish: bool = False,
                     progress: bool = True) -> dict[str, Any]:
    """Run the validation; write estimate.json and estimate.md.

    Raises:
        ValueError: a bad reference, or ``out`` holds tracked files without ``publish``.
        DirtyTreeError: ``publish`` from a checkout with uncommitted changes.
    """
    from advtest.paths import resolve_scenario
    from advtest.scenario.loader import load_scenario

    settings = settings or Settings()
    path = resolve_scenario(scenario)
    spec = load_scenario(path)
    reference = load_reference(references, scenario_sha256=spec.sha256, victim=victim,
                               adversary=adversary)
    folder, commit = output_folder("advtest estimate-validate", publish=publish, out=out,
                                   published=PUBLISHED, scratch=SCRATCH)
    rows = []
    for seed in range(seeds):
        summary, _, _ = importance_run(spec, victim=victim, adversary=adversary,
                                       episodes=episodes, seed=seed, settings=settings)
        rows.append(seed_row(summary, seed, reference))
        if progress:
            r = rows[-1]
            print(f"  seed {seed}: {100 * r['probability']:.3f}% [{100 * r['interval'][0]:.3f}%, "
                  f"{100 * r['interval'][1]:.3f}%] covers MC: {r['covers_mc']}", file=sys.stderr,
                  flush=True)
    shown = checkout_relative(path)  # as the published report names it
    extra: dict[str, Any] = {"reference_commands": [
        f"advtest estimate {shown} --victim {victim} --adversary {adversary} --method mc "
        f"--episodes {r['episodes']} --seed {r['seed']}" for r in reference["runs"]]}
    if commit is not None:
        extra["git_commit"] = commit
    results = {"setup": {"scenario": shown, "scenario_sha256": spec.sha256, "victim": victim,
                         "adversary": adversary, "episodes": episodes, "seeds": seeds,
                         "settings": settings.__dict__},
               "provenance": provenance(command_line(), extra),
               "reference": {k: v for k, v in reference.items() if k != "runs"}
               | {"runs": [{k: v for k, v in r.items() if k != "file"}
                           for r in reference["runs"]]},
               "per_seed": rows, "across_seeds": across(rows, reference)}
    (folder / "estimate.json").write_text(json.dumps(results, indent=2) + "\n",
                                          encoding="utf-8")
    (folder / "estimate.md").write_text(markdown(results), encoding="utf-8")
    results["out"] = str(folder)
    return results


def from_args(args: argparse.Namespace) -> int:
    """``advtest estimate-validate SCENARIO --reference MC.json ... [--seeds R] [--publish]``."""
    if args.publish and args.out is not None:
        raise ValueError("--publish writes reports/search: drop --out")
    results = validate_command(args.scenario, victim=args.victim, adversary=args.adversary,
                               episodes=args.episodes, seeds=args.seeds,
                               references=list(args.reference), out=args.out,
                               publish=args.publish, progress=not args.no_progress)
    print(markdown(results))
    print(f"wrote {results['out']}/estimate.json and estimate.md")
    return 0
