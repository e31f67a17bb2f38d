"""``advtest bench``: the throughput benchmarks of a checkout's ``benchmarks/suite.py``.

The suite is not part of the package (it compares against highway-env, an optional extra, and
times the package from outside): this command loads it from the checkout the package runs from,
as ``python benchmarks/run.py`` does, and says so when there is none (an installed wheel).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from advtest.provenance import REPO_ROOT

SUITE = Path("benchmarks/suite.py")


def load_suite(root: Path = REPO_ROOT) -> ModuleType:
    """``benchmarks/suite.py`` of the checkout at ``root`` as a module.

    Raises:
        ValueError: There is no such file (advtest installed from a wheel, not a checkout).
    """
    path = root / SUITE
    if not path.is_file():
        raise ValueError(f"advtest bench runs the benchmark suite of a checkout ({SUITE}); "
                         f"{root} has none: clone the repository and install it with "
                         "`pip install -e '.[bench]'`")
    spec = importlib.util.spec_from_file_location("advtest_benchmarks_suite", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while being built
    spec.loader.exec_module(module)
    return module


def bench_command(*, quick: bool = False, pyperf: Path | None = None,
                  json_out: Path | None = None) -> int:
    """Print the benchmark table (``quick``: a shorter, noisier run).

    ``pyperf``: also write the timings as a pyperf JSON file; ``json_out``: the figures as JSON.
    """
    argv = ["--quick"] if quick else []
    if pyperf is not None:
        argv += ["--pyperf", str(pyperf)]
    if json_out is not None:
        argv += ["--json", str(json_out)]
    return load_suite().main(argv)


def from_args(args: argparse.Namespace) -> int:
    """``advtest bench [--quick] [--pyperf PATH] [--json PATH]``."""
    return bench_command(quick=args.quick, pyperf=args.pyperf, json_out=args.json)
