"""Scenario parameters that are either fixed or drawn: ``uniform``, ``randint`` and ``choice``.

In YAML a scalar is a fixed value and a mapping with exactly one key draws a value::

    distance: 10.0                  # fixed
    distance: {uniform: [8, 14]}    # float in [lo, hi]
    index: {randint: [2, 7]}        # int in [lo, hi], both ends included
    alignment: {choice: [front, rear]}

Parameter types (``FloatParam``, ``IntParam``, ``SideParam`` ...) are ``Annotated`` unions whose
validator does all the checking itself, so that a bad value gives one clear message instead of
one per union branch. ``support`` and ``draw`` work on any parameter.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Annotated, Any, Literal, TypeAlias

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict

#: Absolute values above this are rejected: no lot is a million kilometres long, and huge
#: numbers would make later arithmetic overflow or enumeration hang.
MAX_ABS_NUMBER = 1e9

#: A ``choice`` longer than this is rejected.
MAX_CHOICES = 1000

Side = Literal["north", "south"]
Alignment = Literal["front", "rear"]
Facing = Literal["in", "out"]


class Uniform(BaseModel):
    """A float drawn uniformly from ``[lo, hi]``."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    uniform: tuple[float, float]

    @property
    def lo(self) -> float:
        """Lower bound."""
        return self.uniform[0]

    @property
    def hi(self) -> float:
        """Upper bound."""
        return self.uniform[1]


class RandInt(BaseModel):
    """An integer drawn uniformly from ``[lo, hi]``, both ends included."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    randint: tuple[int, int]

    @property
    def lo(self) -> int:
        """Lower bound (included)."""
        return self.randint[0]

    @property
    def hi(self) -> int:
        """Upper bound (included)."""
        return self.randint[1]


class Choice(BaseModel):
    """One of the listed values, each equally likely."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    choice: tuple[Any, ...]


Distribution: TypeAlias = Uniform | RandInt | Choice
_DIST_KEYS = ("uniform", "randint", "choice")


def _describe(value: object) -> str:
    if isinstance(value, bool):
        return f"boolean {value!r}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list | tuple):
        return "a list"
    if value is None:
        return "null"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def check_float(value: object, what: str = "a number") -> float:
    """A finite float of sane size from an int or float (never a bool or a string)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"expected {what}, got {_describe(value)}")
    if isinstance(value, int):
        if abs(value) > MAX_ABS_NUMBER:
            raise ValueError(f"number too large (|value| > {MAX_ABS_NUMBER:g})")
        return float(value)
    if not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value!r}")
    if abs(value) > MAX_ABS_NUMBER:
        raise ValueError(f"number too large (|value| > {MAX_ABS_NUMBER:g})")
    return float(value)


def check_int(value: object, what: str = "an integer") -> int:
    """An int of sane size (floats, bools and strings are rejected)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"expected {what}, got {_describe(value)}")
    if abs(value) > MAX_ABS_NUMBER:
        raise ValueError(f"number too large (|value| > {MAX_ABS_NUMBER:g})")
    return value


def _check_literal(allowed: Sequence[str]) -> Callable[[object], str]:
    def check(value: object) -> str:
        if not isinstance(value, str) or value not in allowed:
            options = " or ".join(repr(a) for a in allowed)
            raise ValueError(f"expected {options}, got {_describe(value)}")
        return value

    return check


def _split_distribution(value: dict[Any, Any]) -> tuple[str, list[Any]]:
    if len(value) != 1:
        keys = ", ".join(str(k) for k in value) or "none"
        raise ValueError(
            f"a distribution is a mapping with exactly one key out of uniform, randint, "
            f"choice; got keys: {keys}"
        )
    ((kind, args),) = value.items()
    if kind not in _DIST_KEYS:
        raise ValueError(f"unknown distribution {kind!r}: expected uniform, randint or choice")
    if not isinstance(args, list | tuple):
        raise ValueError(f"{kind} takes a list, got {_describe(args)}")
    return kind, list(args)


def _range(kind: str, args: list[Any], check: Callable[[object], Any]) -> tuple[Any, Any]:
    if len(args) != 2:
        raise ValueError(f"{kind} takes a list [lo, hi] of two values, got {len(args)}")
    try:
        lo, hi = check(args[0]), check(args[1])
    except ValueError as exc:
        raise ValueError(f"{kind}: {exc}") from None
    if lo > hi:
        raise ValueError(f"{kind}: inverted range [{lo}, {hi}] (lo must be <= hi)")
    return lo, hi


def _choice(args: list[Any], check: Callable[[object], Any]) -> Choice:
    if not args:
        raise ValueError("choice: empty list (give at least one value)")
    if len(args) > MAX_CHOICES:
        raise ValueError(f"choice: more than {MAX_CHOICES} values")
    values = []
    for i, item in enumerate(args):
        try:
            values.append(check(item))
        except ValueError as exc:
            raise ValueError(f"choice item {i}: {exc}") from None
    return Choice(choice=tuple(values))


def _param_validator(
    check: Callable[[object], Any], kinds: tuple[str, ...], hint: str
) -> Callable[[object], Any]:
    def validate(value: object) -> Any:
        if isinstance(value, Uniform | RandInt | Choice):
            value = value.model_dump()
        if isinstance(value, dict):
            kind, args = _split_distribution(value)
            if kind not in kinds:
                raise ValueError(f"{kind} is not allowed here: {hint}")
            if kind == "uniform":
                return Uniform(uniform=_range(kind, args, check_float))
            if kind == "randint":
                return RandInt(randint=_range(kind, args, check_int))
            return _choice(args, check)
        return check(value)

    return validate


FloatParam = Annotated[
    float | Uniform | Choice,
    BeforeValidator(
        _param_validator(check_float, ("uniform", "choice"), "use a number, uniform or choice")
    ),
]
"""A float: fixed, ``{uniform: [lo, hi]}`` or ``{choice: [...]}``."""

IntParam = Annotated[
    int | RandInt | Choice,
    BeforeValidator(
        _param_validator(check_int, ("randint", "choice"), "use an integer, randint or choice")
    ),
]
"""An integer: fixed, ``{randint: [lo, hi]}`` or ``{choice: [...]}``."""

_ENUM_HINT = "use a value or {choice: [...]}"
SideParam = Annotated[
    Side | Choice,
    BeforeValidator(_param_validator(_check_literal(("north", "south")), ("choice",), _ENUM_HINT)),
]
"""A row side (``north``/``south``), fixed or a choice."""

AlignmentParam = Annotated[
    Alignment | Choice,
    BeforeValidator(_param_validator(_check_literal(("front", "rear")), ("choice",), _ENUM_HINT)),
]
"""A parking alignment (``front`` nose-in, ``rear`` reverse-in), fixed or a choice."""

FacingParam = Annotated[
    Facing | Choice,
    BeforeValidator(_param_validator(_check_literal(("in", "out")), ("choice",), _ENUM_HINT)),
]
"""How a parked car faces (``in`` nose into the slot, ``out`` nose to the aisle), or a choice."""


def is_fixed(param: object) -> bool:
    """Whether a parameter is a fixed value (not a distribution)."""
    return not isinstance(param, Uniform | RandInt | Choice)


def support(param: Any) -> tuple[Any, ...]:
    """Values a parameter can take: for ``uniform`` its two ends, else every value."""
    if isinstance(param, Uniform):
        return param.uniform
    if isinstance(param, RandInt):
        return tuple(range(param.lo, param.hi + 1))
    if isinstance(param, Choice):
        return param.choice
    return (param,)


def bounds(param: Any) -> tuple[Any, Any]:
    """The least and greatest value a numeric parameter can take."""
    if isinstance(param, Uniform | RandInt):
        return param.lo, param.hi
    if isinstance(param, Choice):
        return min(param.choice), max(param.choice)
    return param, param


def support_size(param: Any) -> int:
    """Number of distinct values of a discrete parameter (2 for a uniform's ends)."""
    if isinstance(param, RandInt):
        return param.hi - param.lo + 1
    return len(support(param))


def draw(param: Any, rng: np.random.Generator) -> Any:
    """One value of ``param``; fixed values consume no randomness. Returns Python scalars."""
    if isinstance(param, Uniform):
        return float(rng.uniform(param.lo, param.hi))
    if isinstance(param, RandInt):
        return int(rng.integers(param.lo, param.hi + 1))
    if isinstance(param, Choice):
        value = param.choice[int(rng.integers(len(param.choice)))]
        return value
    return param
