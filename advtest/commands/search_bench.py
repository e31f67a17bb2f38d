"""``advtest search-bench``: corner-case search methods on one scenario, victim and budget.

Random sampling, falsify, CMA-ES, cross-entropy, VerifAI's samplers and the learned
adversaries; the engine is :mod:`advtest.search_bench`.

Writes ``OUT/results.json`` (setup, provenance, per-seed figures and their summaries across
seeds), ``OUT/report.md`` (the table) and ``OUT/failure_rates.svg``. ``--publish`` writes the
committed ``reports/search`` from a clean checkout, like ``advtest family --publish``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from advtest.commands.family import output_folder
from advtest.harness.study import command_line, provenance
from advtest.paths import DEFAULT_VICTIM
from advtest.provenance import checkout_relative
from advtest.search_bench import (
    DEFAULT_METHODS,
    METHODS,
    benchmark,
    rate_plot,
    report_markdown,
)

PUBLISHED_SEARCH = Path("reports/search")
SCRATCH_SEARCH = Path("runs/search")
#: The published run's scenario (the learned adversaries were trained on it).
DEFAULT_SCENARIO = "adjacent_exit"


def search_bench_command(*, scenario: str = DEFAULT_SCENARIO, victim: str = DEFAULT_VICTIM,
                         adversary: str = "none", budget: int = 300, seeds: int = 3,
                         methods: list[str] | None = None, out: Path | None = None,
                         publish: bool = False, progress: bool = True) -> dict[str, Any]:
    """Run the benchmark; write results.json, report.md and failure_rates.svg.

    Raises:
        ValueError: an unknown method, or ``out`` holds tracked files without ``publish``.
        DirtyTreeError: ``publish`` from a checkout with uncommitted changes.
    """
    from advtest.paths import resolve_scenario
    from advtest.scenario.loader import load_scenario

    methods = list(methods or DEFAULT_METHODS)
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ValueError(f"unknown method(s) {', '.join(unknown)}; known: {', '.join(METHODS)}")
    path = resolve_scenario(scenario)
    spec = load_scenario(path)
    folder, commit = output_folder("advtest search-bench", publish=publish, out=out,
                                   published=PUBLISHED_SEARCH, scratch=SCRATCH_SEARCH)

    def say(line: str) -> None:
        if progress:
            print(f"  {line}", file=sys.stderr, flush=True)

    found = benchmark(spec, str(path), victim=victim, adversary=adversary, budget=budget,
                      seeds=seeds, methods=methods, progress=say)
    extra: dict[str, Any] = {"cpu_time": "time.process_time of the benchmark process, which "
                                         "plays every episode (no worker processes)"}
    if commit is not None:
        extra["git_commit"] = commit
    shown = checkout_relative(path)  # as the published report names it
    results = {"setup": {"scenario": shown, "scenario_name": spec.name,
                         "scenario_sha256": spec.sha256, "victim": victim,
                         "adversary": adversary, "budget": budget, "seeds": seeds,
                         "methods": methods},
               "provenance": provenance(command_line(), extra), **found}
    (folder / "results.json").write_text(json.dumps(results, indent=2) + "\n",
                                         encoding="utf-8")
    (folder / "report.md").write_text(report_markdown(results), encoding="utf-8")
    (folder / "failure_rates.svg").write_text(rate_plot(results), encoding="utf-8")
    results["out"] = str(folder)
    return results


def from_args(args: argparse.Namespace) -> int:
    """``advtest search-bench [SCENARIO] [--budget N] [--seeds R] [--publish]``."""
    if args.publish and args.out is not None:
        raise ValueError("--publish writes reports/search: drop --out")
    methods = [m.strip() for m in args.methods.split(",") if m.strip()] if args.methods else None
    results = search_bench_command(
        scenario=args.scenario, victim=args.victim, adversary=args.adversary,
        budget=args.budget, seeds=args.seeds, methods=methods, out=args.out,
        publish=args.publish, progress=not args.no_progress)
    print(report_markdown(results))
    print(f"wrote {results['out']}/results.json, report.md and failure_rates.svg")
    return 0
