"""Where shipped defaults live, from a checkout or from an installed wheel.

In a checkout, ``scenarios/`` and ``policies/`` sit beside the package; in a wheel they are
installed as ``advtest/_shipped/{scenarios,policies}`` (see pyproject's package data).
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _shipped(kind: str) -> Path:
    checkout = _PACKAGE.parent / kind
    if checkout.is_dir():
        return checkout
    return _PACKAGE / "_shipped" / kind


def scenarios_dir() -> Path:
    """The folder of shipped scenarios."""
    return _shipped("scenarios")


def policies_dir() -> Path:
    """The folder of shipped policies and their MANIFEST.yaml."""
    return _shipped("policies")


def shipped_scenario(name: str) -> Path:
    """Path of a shipped scenario by file stem (``nominal``, ``adjacent_exit``, ...)."""
    return scenarios_dir() / f"{name}.yaml"


def resolve_scenario(name_or_path: str | Path) -> Path:
    """A path as given if it exists, else the shipped scenario of that stem."""
    path = Path(name_or_path)
    if path.exists() or path.suffix in (".yaml", ".yml") or "/" in str(name_or_path):
        return path
    return shipped_scenario(str(name_or_path))


def configs_dir() -> Path:
    """The folder of shipped training configs."""
    return _shipped("configs")


def config_path(name: str | Path) -> Path:
    """A config path as given if it is a file, else the shipped config of that name."""
    path = Path(name)
    if path.is_file():
        return path
    return configs_dir() / path.name
