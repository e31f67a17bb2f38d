"""``advtest bench [--quick]``: the throughput benchmarks of a checkout's ``benchmarks/suite.py``.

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


def bench_command(*, quick: bool = False) -> int:
    """Print the benchmark table (``quick``: a shorter, noisier run)."""
    return load_suite().main(["--quick"] if quick else [])


def from_args(args: argparse.Namespace) -> int:
    """``advtest bench [--quick]``."""
    return bench_command(quick=args.quick)
