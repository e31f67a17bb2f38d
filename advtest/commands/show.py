"""``advtest show SCENARIO --out FILE.svg|png``: draw one sampled layout of a scenario."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from advtest.paths import resolve_scenario
from advtest.report.figures import show_figure
from advtest.scenario.loader import load_scenario
from advtest.scenario.sampling import sample_layout


def show_command(scenario: str, out: Path, *, seed: int = 0) -> int:
    """Draw the layout of ``scenario`` sampled with ``seed`` into ``out`` (.svg or .png)."""
    if out.suffix.lower() not in (".svg", ".png"):
        print(f"advtest: --out must end in .svg or .png, got {out}", file=sys.stderr)
        return 1
    layout = sample_layout(load_scenario(resolve_scenario(scenario)), seed)
    show_figure(layout, out)
    print(f"wrote {out}")
    return 0


def from_args(args: argparse.Namespace) -> int:
    """``advtest show SCENARIO [--seed N] --out FILE``."""
    return show_command(args.scenario, args.out, seed=args.seed)
