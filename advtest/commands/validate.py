"""``advtest validate``: check scenario files; light imports only.

This module must stay importable without torch, gymnasium, stable-baselines3, scipy or
matplotlib so that validating scenarios in CI is fast (``tests/test_layers.py`` checks it).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from advtest.paths import resolve_scenario
from advtest.scenario.errors import ScenarioError
from advtest.scenario.loader import find_scenarios, load_scenario


def validate_command(
    paths: Sequence[str | Path],
    *,
    stdout: TextIO | None = None,
    stderr: TextIO | None = None,
) -> int:
    """Validate scenario files, folders or shipped scenarios by stem (``nominal``).

    A folder means every ``*.yaml``/``*.yml`` inside.

    Prints ``OK path`` per valid file to ``stdout`` and one located line per problem to
    ``stderr``. Also samples each valid scenario once (seed 0) to prove it is drawable.

    Returns:
        0 if every file is valid, 1 if any is invalid or missing (or none was found).
    """
    out = stdout or sys.stdout
    err = stderr or sys.stderr
    status = 0
    checked = 0
    for entry in paths:
        path = Path(entry)
        if not path.exists():
            shipped = resolve_scenario(entry)  # a shipped scenario's stem, as `advtest run` takes
            path = shipped if shipped.is_file() else path
        if not path.exists():
            print(f"{entry}: no such file", file=err)
            status = 1
            continue
        files = find_scenarios([path])
        if path.is_dir() and not files:
            print(f"{entry}: no scenario files (*.yaml, *.yml) in this folder", file=err)
            status = 1
        for file in files:
            checked += 1
            try:
                spec = load_scenario(file)
                spec.sample(0)
            except ScenarioError as exc:
                print(str(exc.located(str(file))), file=err)
                status = 1
            else:
                print(f"OK {file}", file=out)
    if not paths:
        print("validate: give at least one scenario file or folder", file=err)
        return 1
    return status


def from_args(args: argparse.Namespace) -> int:
    """``advtest validate PATH...``."""
    return validate_command(list(args.paths))
