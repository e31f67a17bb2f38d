"""The import graph of advtest/ runs downward only: no module imports a layer above its own.

Every ``import advtest...`` / ``from advtest... import`` statement counts, function-local ones
included (a lazy import is still a dependency). Within a layer, imports are free.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "advtest"

#: Layers, lowest first; a module belongs to the longest prefix listed.
LAYERS: tuple[tuple[str, ...], ...] = (
    # Ground floor: contracts and domain-free helpers (import nothing above).
    ("advtest", "advtest.records", "advtest.stats", "advtest.paths", "advtest.provenance",
     "advtest.spaces"),
    ("advtest.metric_registry",),
    ("advtest.metrics",),
    ("advtest.scenario",),
    ("advtest.sim",),
    ("advtest.envs",),
    ("advtest.agents", "advtest.spec_contract", "advtest.bridges"),
    ("advtest.harness",),
    ("advtest.report",),
    ("advtest.train",),
    # Top floor: command bodies and entry points.
    ("advtest.strategies", "advtest.falsify", "advtest.estimate", "advtest.search_bench",
     "advtest.commands",
     "advtest.attack", "advtest.pytest_plugin", "advtest.cli"),
)

#: Upward imports known today, each fixed by the lead in the engine rooms (issue #18.1); remove
#: an entry when its import is gone (the test fails on stale entries too).
KNOWN_VIOLATIONS: frozenset[tuple[str, str]] = frozenset()


def _module_name(path: Path, root: Path = ROOT) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> tuple[int, str]:
    best: tuple[int, str] | None = None
    for index, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and (
                    best is None or len(prefix) > len(best[1])):
                best = (index, prefix)
    assert best is not None, f"{module} is in no layer: add it to LAYERS"
    return best


def _imports(path: Path, root: Path = ROOT) -> list[tuple[str, int]]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    package = _module_name(path, root).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names if a.name.split(".")[0]
                      == "advtest"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the package
                base = package[: len(package) - node.level + 1]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            if name.split(".")[0] == "advtest":
                found.append((name, node.lineno))
    return found


def _upward_imports(root: Path = ROOT) -> dict[tuple[str, str], list[str]]:
    upward: dict[tuple[str, str], list[str]] = {}
    for path in sorted((root / "advtest").rglob("*.py")):
        module = _module_name(path, root)
        own, _ = _layer(module)
        for target, line in _imports(path, root):
            other, prefix = _layer(target)
            if other > own:
                key = (module, prefix)
                upward.setdefault(key, []).append(
                    f"{path.relative_to(root)}:{line}: {module} imports {target}")
    return upward


def test_no_import_runs_up_the_layers() -> None:
    upward = _upward_imports()
    new = {k: v for k, v in upward.items() if k not in KNOWN_VIOLATIONS}
    assert not new, "upward imports:\n" + "\n".join(line for v in new.values() for line in v)


def test_known_violations_are_still_there() -> None:
    stale = KNOWN_VIOLATIONS - set(_upward_imports())
    assert not stale, f"fixed, remove from KNOWN_VIOLATIONS: {sorted(stale)}"


def test_the_checker_sees_upward_imports(tmp_path: Path) -> None:
    package = tmp_path / "advtest"
    (package / "harness").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "records.py").write_text("def f():\n    from advtest.report.build import x\n")
    (package / "harness" / "__init__.py").write_text("")
    (package / "harness" / "study.py").write_text("from ..train import manifest\n"
                                                  "from . import runner\n")
    found = _upward_imports(tmp_path)
    assert set(found) == {("advtest.records", "advtest.report"),
                          ("advtest.harness.study", "advtest.train")}


def test_every_module_has_a_layer() -> None:
    for path in PACKAGE.rglob("*.py"):
        _layer(_module_name(path))


_NO_HEAVY = """
import sys
from advtest.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
heavy = sorted(m for m in ("torch", "stable_baselines3", "scipy", "gymnasium", "matplotlib")
               if m in sys.modules)
print("HEAVY", ",".join(heavy))
sys.exit(code)
"""


@pytest.mark.parametrize("argv", [["--help"], ["validate", str(ROOT / "scenarios")],
                                  ["run", "--help"]])
def test_help_and_validate_import_no_torch(argv: list[str]) -> None:
    done = subprocess.run([sys.executable, "-c", _NO_HEAVY, *argv], capture_output=True,
                          text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    heavy = done.stdout.strip().splitlines()[-1]
    assert heavy == "HEAVY", heavy


def test_the_pytest_plugin_loads_no_engine() -> None:
    """Every pytest session of an environment with advtest installed loads the plugin."""
    code = ("import sys, advtest.pytest_plugin\n"
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'scipy', "
            "'pydantic', 'gymnasium', 'torch', 'stable_baselines3', 'matplotlib'}))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]", done.stdout
