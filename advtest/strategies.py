"""Hypothesis strategies for parking scenarios: ``parking_scenarios()`` and ``layouts()``.

Both are built with ``@st.composite`` from integers, floats, booleans and ``sampled_from``, each
ordered so that it shrinks toward the simplest lot: one row, few slots, the target at the west
end, no parked cars, fixed values rather than distributions, nose-in parking. Every drawn
:class:`~advtest.scenario.ScenarioSpec` passes the semantic checks by construction (the
victim starts in the aisle, west of the target; all vehicles sit in distinct slots of the
target's row for every value the target index can take).

Example::

    from hypothesis import given
    from advtest.strategies import layouts, parking_scenarios

    @given(parking_scenarios(max_vehicles=1, adversaries=1))
    def test_round_trip(spec): ...

Invalid arguments (a negative bound, ``min_* > max_*``, more vehicles than a row can hold)
raise ``hypothesis.errors.InvalidArgument`` as soon as the strategy is made.
"""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from advtest.scenario.layout import Layout
from advtest.scenario.spec import ScenarioSpec

#: Most adversaries a drawn scenario may have.
MAX_ADVERSARIES = 4
#: Largest row a strategy may draw (keeps examples small and fast to step).
MAX_SLOTS = 40


def _check_int(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InvalidArgument(f"{name}={value!r} must be an integer")
    if not lo <= value <= hi:
        raise InvalidArgument(f"{name}={value!r} must be in [{lo}, {hi}]")
    return value


def _check_bounds(names: tuple[str, str], lo: int, hi: int) -> None:
    if lo > hi:
        raise InvalidArgument(f"{names[0]}={lo} must not exceed {names[1]}={hi}")


def _validate(min_vehicles: int, max_vehicles: int, min_slots: int, max_slots: int,
              adversaries: int | None, two_rows: bool | None) -> tuple[int, int]:
    """Checked arguments; returns the (min, max) adversary count."""
    _check_int("min_vehicles", min_vehicles, 0, MAX_SLOTS - 1)
    _check_int("max_vehicles", max_vehicles, 0, MAX_SLOTS - 1)
    _check_bounds(("min_vehicles", "max_vehicles"), min_vehicles, max_vehicles)
    _check_int("min_slots", min_slots, 1, MAX_SLOTS)
    _check_int("max_slots", max_slots, 1, MAX_SLOTS)
    _check_bounds(("min_slots", "max_slots"), min_slots, max_slots)
    if adversaries is None:
        adv = (0, 1)
    else:
        n = _check_int("adversaries", adversaries, 0, MAX_ADVERSARIES)
        adv = (n, n)
    if two_rows is not None and not isinstance(two_rows, bool):
        raise InvalidArgument(f"two_rows={two_rows!r} must be True, False or None")
    if min_vehicles + adv[0] + 1 > max_slots:
        raise InvalidArgument(
            f"min_vehicles={min_vehicles} parked cars and {adv[0]} adversaries need "
            f"{min_vehicles + adv[0] + 1} slots with the target, more than max_slots={max_slots}")
    return adv


def _maybe_range(draw: Any, lo: float, hi: float, width: float, *, places: int = 2) -> Any:
    """A fixed float in [lo, hi] or, less simply, a ``uniform`` sub-range of it."""
    centre = round(draw(st.floats(lo, hi, allow_nan=False)), places)
    centre = min(max(centre, lo), hi)
    if not draw(st.booleans()):
        return centre
    half = round(draw(st.floats(0.0, width / 2, allow_nan=False)), places)
    return {"uniform": [max(lo, centre - half), min(hi, centre + half)]}


def _maybe_choice(draw: Any, values: tuple[str, ...]) -> Any:
    """A fixed value or, less simply, a ``choice`` between all of them."""
    if draw(st.booleans()):
        return {"choice": list(values)}
    return draw(st.sampled_from(values))


@st.composite
def _scenario_data(draw: Any, min_vehicles: int, max_vehicles: int, min_slots: int,
                   max_slots: int, adversaries: tuple[int, int],
                   two_rows: bool | None) -> dict[str, Any]:
    n_adv = draw(st.integers(adversaries[0], min(adversaries[1], max_slots - 1 - min_vehicles)))
    n_env = draw(st.integers(min_vehicles, min(max_vehicles, max_slots - 1 - n_adv)))
    n_slots = draw(st.integers(max(min_slots, n_env + n_adv + 1), max_slots))
    rows_two = draw(st.booleans()) if two_rows is None else two_rows
    target_side = draw(st.sampled_from(("north", "south"))) if rows_two else "north"
    rows = [{"side": target_side, "slots": n_slots}]
    if rows_two:
        other = "south" if target_side == "north" else "north"
        rows.append({"side": other, "slots": draw(st.integers(min_slots, max_slots))})

    # Slot positions: the target first, then the adversaries, then the parked cars.
    positions = draw(st.lists(st.integers(0, n_slots - 1), unique=True,
                              min_size=1 + n_adv + n_env, max_size=1 + n_adv + n_env))
    target = positions[0]
    offsets = [p - target for p in positions[1:]]
    # The target index may vary as long as every vehicle stays in the row.
    index_lo = max([0] + [-o for o in offsets])
    index_hi = min([n_slots - 1] + [n_slots - 1 - o for o in offsets])
    index: Any = target
    if draw(st.booleans()):
        lo = draw(st.integers(index_lo, target))
        hi = draw(st.integers(target, index_hi))
        index = target if lo == hi else {"randint": [lo, hi]}
    target_spec: dict[str, Any] = {"row": target_side, "index": index,
                                   "alignment": _maybe_choice(draw, ("front", "rear"))}

    adversary_specs = [{"slot_offset": o, "facing": _maybe_choice(draw, ("in", "out"))}
                       for o in offsets[:n_adv]]
    env_offsets = sorted(offsets[n_adv:])
    environment: dict[str, Any] = {}
    if env_offsets:
        if isinstance(index, int) and draw(st.booleans()):
            # Random placement among the free slots near the target.
            within = max(abs(o) for o in env_offsets)
            environment = {"count": len(env_offsets), "within": within}
        else:
            environment = {"slots": [{"offset": o, "facing": draw(st.sampled_from(("in", "out")))}
                                     for o in env_offsets]}

    data: dict[str, Any] = {
        "name": f"drawn-{n_slots}-{n_adv}-{n_env}",
        "description": "drawn by advtest.strategies.parking_scenarios",
        "lot": {
            "slot_width": _maybe_range(draw, 2.4, 3.5, 0.4),
            "slot_depth": _maybe_range(draw, 5.0, 6.5, 0.5),
            "aisle_width": _maybe_range(draw, 6.0, 8.5, 1.0),
            "rows": rows,
        },
        "target": target_spec,
        "adversaries": adversary_specs,
        "victim": {
            "distance": _maybe_range(draw, 2.0, 12.0, 4.0),
            "lateral": _maybe_range(draw, -1.0, 1.0, 1.0),
            "heading": _maybe_range(draw, -10.0, 10.0, 10.0),
        },
        "episode": {"timeout": draw(st.sampled_from((120, 30, 60))), "control_hz": 10},
    }
    if environment:
        data["environment_vehicles"] = environment
    return data


def parking_scenarios(*, min_vehicles: int = 0, max_vehicles: int = 2, min_slots: int = 1,
                      max_slots: int = 12, adversaries: int | None = None,
                      two_rows: bool | None = None) -> st.SearchStrategy[ScenarioSpec]:
    """Valid scenario specs, distributions included.

    Args:
        min_vehicles: Fewest parked environment cars (E), >= 0.
        max_vehicles: Most parked environment cars (E), >= ``min_vehicles``.
        min_slots: Fewest slots per row, >= 1 (the target's row is widened to hold every car).
        max_slots: Most slots per row, <= 40.
        adversaries: Exactly this many adversaries (0 to 4); None draws 0 or 1.
        two_rows: True for two facing rows, False for one, None to draw either.

    Returns:
        A strategy of ``ScenarioSpec`` (built in Python: ``source_path`` and ``sha256`` None).

    Raises:
        InvalidArgument: On bad bounds.
    """
    adv = _validate(min_vehicles, max_vehicles, min_slots, max_slots, adversaries, two_rows)

    @st.composite
    def specs(draw: Any) -> ScenarioSpec:
        data = draw(_scenario_data(min_vehicles, max_vehicles, min_slots, max_slots, adv,
                                   two_rows))
        return ScenarioSpec.model_validate(data)

    return specs()


def layouts(*, min_vehicles: int = 0, max_vehicles: int = 2, min_slots: int = 1,
            max_slots: int = 12, adversaries: int | None = None,
            two_rows: bool | None = None) -> st.SearchStrategy[Layout]:
    """Concrete layouts: a ``parking_scenarios()`` draw sampled with a drawn seed.

    Takes the same arguments as :func:`parking_scenarios`.

    Raises:
        InvalidArgument: On bad bounds.
    """
    scenarios = parking_scenarios(min_vehicles=min_vehicles, max_vehicles=max_vehicles,
                                  min_slots=min_slots, max_slots=max_slots,
                                  adversaries=adversaries, two_rows=two_rows)

    @st.composite
    def draws(draw: Any) -> Layout:
        spec = draw(scenarios)
        seed = draw(st.integers(0, 2**32 - 1))
        return spec.sample(seed)

    return draws()
