"""A scenario's free parameters and fixing them to values: what falsify and estimate search.

A spec's *free parameters* are its ``uniform``, ``randint`` and ``choice`` distributions (lot
sizes, target index and alignment, adversary offsets and facings, environment car count, victim
start ...), each named by its dotted path (``victim.distance``, ``adversaries.0.facing``). The
placement of randomly placed environment cars and each car's facing are not free parameters:
they depend on other draws (the target index, the adversaries' slots), so they are drawn by
:func:`place_environment` once the free parameters have values, through a :class:`Drawer` (a
Hypothesis ``draw`` for ``advtest falsify``, a numpy generator for ``advtest estimate``).

With :class:`NominalDrawer` the placement follows the scenario's own sampler (a uniformly random
set of the free slots, each facing drawn on its own), so a scenario built by
:func:`fixed_spec` from nominally drawn free parameters and a nominal placement is distributed
as ``sample_layout`` draws it.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np

from advtest.scenario.spec import ScenarioSpec

DISTRIBUTIONS = ("uniform", "randint", "choice")
#: Paths below which distributions are drawn by :func:`place_environment`, not as parameters.
_PLACED = (("environment_vehicles", "facing"),)
_RANDOM_FACING = {"choice": ["in", "out"]}

ParamPath = tuple[str | int, ...]


def is_distribution(value: Any) -> bool:
    """Whether spec data ``value`` is a distribution mapping (``{uniform: [lo, hi]}`` ...)."""
    return (isinstance(value, dict) and len(value) == 1
            and next(iter(value)) in DISTRIBUTIONS)


@dataclass(frozen=True)
class FreeParameter:
    """One distribution of a spec.

    Attributes:
        path: Keys and list indices from the spec data's root to the distribution.
        kind: ``uniform``, ``randint`` or ``choice``.
        args: ``(lo, hi)`` for ``uniform`` and ``randint``, the listed values for ``choice``.
    """

    path: ParamPath
    kind: Literal["uniform", "randint", "choice"]
    args: tuple[Any, ...]

    @property
    def name(self) -> str:
        """The dotted path, e.g. ``victim.distance`` or ``adversaries.0.facing``."""
        return ".".join(str(p) for p in self.path)

    @property
    def values(self) -> tuple[Any, ...]:
        """The values of a discrete parameter (``randint`` both ends included)."""
        if self.kind == "randint":
            return tuple(range(int(self.args[0]), int(self.args[1]) + 1))
        if self.kind == "choice":
            return tuple(self.args)
        raise ValueError(f"{self.name} is continuous (uniform)")


def spec_search_data(spec: ScenarioSpec) -> dict[str, Any]:
    """The spec as plain data, its ``expect`` section dropped (a fixed case has no gates)."""
    from advtest.scenario.dump import spec_to_data

    data = spec_to_data(spec)
    data.pop("expect", None)
    return data


def free_parameters(data: dict[str, Any]) -> list[FreeParameter]:
    """The free parameters of spec data, in document order."""
    found: list[FreeParameter] = []

    def walk(value: Any, path: ParamPath) -> None:
        if path in _PLACED:
            return
        if is_distribution(value):
            ((kind, args),) = value.items()
            found.append(FreeParameter(path, kind, tuple(args)))
        elif isinstance(value, dict):
            for key, item in value.items():
                walk(item, (*path, key))
        elif isinstance(value, list):
            for i, item in enumerate(value):
                walk(item, (*path, i))

    walk(data, ())
    return found


def assign(data: dict[str, Any], parameters: Sequence[FreeParameter],
           values: Sequence[Any]) -> dict[str, Any]:
    """A deep copy of ``data`` with each parameter's distribution replaced by its value."""
    out = copy.deepcopy(data)
    for parameter, value in zip(parameters, values, strict=True):
        node: Any = out
        for key in parameter.path[:-1]:
            node = node[key]
        node[parameter.path[-1]] = value
    return out


class Drawer(Protocol):
    """Draws what :func:`place_environment` leaves to chance."""

    def value(self, distribution: dict[str, Any]) -> Any:
        """One value of a distribution mapping."""

    def subset(self, values: list[int], size: int) -> list[int]:
        """``size`` distinct items of ``values``."""


class Infeasible(Exception):
    """The drawn values leave fewer free slots than environment cars to place."""


def place_environment(data: dict[str, Any], drawer: Drawer) -> None:
    """Replace a random placement of parked cars in ``data`` by explicit slots and facings.

    The free parameters must already have values (the target, the adversaries, the count).

    Raises:
        Infeasible: More cars than free slots within reach of the target.
    """
    from advtest.scenario.checks import free_env_offsets

    env = data.get("environment_vehicles") or {}
    facing = env.get("facing") or _RANDOM_FACING

    def facing_of(given: Any) -> Any:
        chosen = given or facing
        return drawer.value(chosen) if is_distribution(chosen) else chosen

    if env.get("slots") is not None:
        slots = [{"offset": s["offset"], "facing": facing_of(s.get("facing"))}
                 for s in env["slots"]]
    else:
        count = int(env.get("count") or 0)
        target = data["target"]
        rows = data["lot"]["rows"]
        side = target.get("row") or rows[0]["side"]
        n_slots = next(int(r["slots"]) for r in rows if r["side"] == side)
        taken = {int(a["slot_offset"]) for a in data.get("adversaries") or []}
        free = free_env_offsets(int(target["index"]), n_slots, int(env.get("within", 2)), taken)
        if count > len(free):
            raise Infeasible(f"{count} environment vehicles, {len(free)} free slots")
        offsets = sorted(drawer.subset(free, count)) if count else []
        slots = [{"offset": o, "facing": facing_of(None)} for o in offsets]
    data["environment_vehicles"] = {"within": env.get("within", 2), "slots": slots}


def fixed_spec(data: dict[str, Any]) -> ScenarioSpec:
    """The fixed scenario of data whose distributions all have values.

    Raises:
        ScenarioError: The values do not make a valid scenario.
    """
    from advtest.scenario.dump import fix_layout_spec

    candidate = ScenarioSpec.model_validate(data)
    # Normalise through the sampler: whatever is left random becomes a value.
    return fix_layout_spec(candidate, candidate.sample(0))


class NominalDrawer:
    """Draws as the scenario's sampler does, from a numpy generator."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def value(self, distribution: dict[str, Any]) -> Any:
        """A uniform draw from a ``uniform``, ``randint`` or ``choice`` mapping."""
        ((kind, args),) = distribution.items()
        if kind == "uniform":
            return float(self.rng.uniform(float(args[0]), float(args[1])))
        if kind == "randint":
            return int(self.rng.integers(int(args[0]), int(args[1]) + 1))
        return args[int(self.rng.integers(len(args)))]

    def subset(self, values: list[int], size: int) -> list[int]:
        """A uniformly random set of ``size`` items."""
        picks = self.rng.choice(len(values), size=size, replace=False)
        return [values[int(k)] for k in picks]
