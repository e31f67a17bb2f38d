"""``advtest report DIR...``: rebuild reports from run or study folders' records."""

from __future__ import annotations

import argparse
from pathlib import Path

from advtest.harness.study import command_line
from advtest.report.build import rebuild_reports


def report_command(dirs: list[Path], *, out: Path | None = None, baseline: Path | None = None,
                   compare: bool = False) -> int:
    """Rebuild ``report.html``/``report.md`` into ``out`` (default: the first folder)."""
    path = rebuild_reports(list(dirs), out or dirs[0], baseline, command=command_line(),
                           compare_runs=compare)
    print(f"wrote {path} and {path.with_suffix('.md')}")
    return 0


def from_args(args: argparse.Namespace) -> int:
    """``advtest report DIR... [--baseline DIR] [--compare] [--out DIR]``."""
    return report_command(list(args.dirs), out=args.out, baseline=args.baseline,
                          compare=args.compare)
