"""Where shipped defaults live, from a checkout or from an installed wheel.

In a checkout, ``scenarios/``, ``policies/`` and ``configs/`` sit beside the package; in a wheel
they are installed as ``advtest/_shipped/{scenarios,policies,configs}`` (see pyproject's package
data; in a checkout those are symlinks to the top-level folders).
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent

#: The victim every command, the pytest plugin and the study use when none is named: a shipped
#: kind (``advtest.agents.policies.SHIPPED_NAMES``). The shipped ``zero-sum`` and ``safe``
#: adversaries are trained against it in ``adjacent_exit``.
DEFAULT_VICTIM = "victim_rl"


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


def configs_dir() -> Path:
    """The folder of shipped training configs (``victim.yaml``, ``hardening.yaml``, ...)."""
    return _shipped("configs")


def shipped_scenario(name: str) -> Path:
    """Path of a shipped scenario by file stem (``nominal``, ``adjacent_exit``, ...)."""
    return scenarios_dir() / f"{name}.yaml"


def shipped_config(name: str) -> Path:
    """Path of a shipped config by file stem (``victim``, ``hardening_rounds``, ...)."""
    return configs_dir() / f"{name}.yaml"


def resolve_scenario(name_or_path: str | Path) -> Path:
    """A scenario file as given if it is one, else the shipped scenario of that stem.

    A bare stem (no ``/``, no ``.yaml``/``.yml``) names a shipped scenario unless a *file* of
    that name exists: a folder of that name (``advtest run nominal --out nominal``) does not
    shadow it.
    """
    path = Path(name_or_path)
    if path.is_file() or path.suffix in (".yaml", ".yml") or "/" in str(name_or_path):
        return path
    return shipped_scenario(str(name_or_path))


def scenario_files(folder: str | Path) -> list[Path]:
    """The scenario files (``*.yaml``) of a folder, sorted; ValueError if it has none."""
    members = sorted(Path(folder).glob("*.yaml"))
    if not members:
        raise ValueError(f"{folder} holds no scenario (*.yaml) files")
    return members


def resolve_config(name_or_path: str | Path) -> Path:
    """A config file as given if it exists, else the shipped one it names.

    ``configs/victim.yaml`` (the CLI's defaults, relative to a checkout) is used as given when it
    exists from the current folder, which keeps the paths recorded in manifests as they were;
    elsewhere (an installed wheel, another folder) it is the shipped ``victim.yaml``. A bare stem
    (``victim``) names a shipped config. Any other path is returned as given, so that a missing
    file is reported under the name the user typed.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    text = str(name_or_path)
    if "/" not in text and path.suffix not in (".yaml", ".yml"):
        return shipped_config(text)
    if not path.is_absolute() and path.parts[:1] == ("configs",) and len(path.parts) == 2:
        shipped = configs_dir() / path.name
        if shipped.is_file():
            return shipped
    return path


def config_path(name: str | Path) -> Path:
    """A config by path or by the name of a shipped one (see ``resolve_config``)."""
    path = Path(name)
    if path.is_file():
        return path
    return resolve_config(Path("configs") / path.name)
