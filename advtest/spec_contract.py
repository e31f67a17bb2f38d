"""The policy contract: what advtest gives a victim or adversary policy and what it expects back.

One description, versioned with the env (``CONTRACT_VERSION`` equals the env version it
describes), from which ``advtest spec victim|adversary [--json]`` and ``docs/victim_contract.md``
are produced (a test checks that the page matches this module, and that the element counts and
bounds match the env's observation spaces). Sizes, scales and bounds are read from the env code,
not retyped, so they cannot drift apart silently.

Regenerate the page after editing this module::
    python -m advtest.spec_contract --markdown > docs/victim_contract.md
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from typing import Any, Literal

from advtest.envs.adversarial import adversary_observation_space
from advtest.envs.core import (
    ADVERSARY_FRAME,
    N_FRAMES,
    N_RAYS,
    POSITION_SCALE_M,
    RANGE_MAX_M,
    VICTIM_FRAME,
)
from advtest.envs.parking import victim_observation_space
from advtest.scenario.spec import EpisodeSpec, VehicleSpec

#: The env version this contract describes (advtest.envs.ENV_VERSION once the v1 envs land).
CONTRACT_VERSION = 1

Role = Literal["victim", "adversary"]
ROLES: tuple[Role, ...] = ("victim", "adversary")


@dataclass(frozen=True)
class Element:
    """One float of an observation frame.

    Attributes:
        index: Position in the frame (0-based).
        name: Short name.
        meaning: What it measures.
        unit: Physical unit of the raw quantity before scaling.
        frame: Reference frame of the quantity.
        scale: Divisor applied (observation = raw / scale); 1 for unscaled values.
        low: Lower bound the observation is clipped to.
        high: Upper bound the observation is clipped to.
    """

    index: int
    name: str
    meaning: str
    unit: str
    frame: str
    scale: str
    low: float
    high: float


@dataclass(frozen=True)
class ActionElement:
    """One component of the action vector.

    Attributes:
        index: Position in the action (0-based).
        name: Control it drives.
        mapping: How the value in [low, high] becomes the control.
        low: Lower bound of the action box.
        high: Upper bound of the action box.
    """

    index: int
    name: str
    mapping: str
    low: float
    high: float


def _vehicle_defaults() -> dict[str, float]:
    v, e = VehicleSpec(), EpisodeSpec()
    return {"max_speed": v.max_speed, "max_reverse_speed": v.max_reverse_speed,
            "max_steer": v.max_steer, "max_steer_rate": v.max_steer_rate,
            "max_accel": v.max_accel, "max_brake": v.max_brake,
            "control_hz": e.control_hz, "physics_substeps": e.physics_substeps,
            "timeout": e.timeout}


TARGET_FRAME = "target slot"
RANGE_NOTE = (f"range readings are {RANGE_MAX_M:g} m (1 after scaling) when nothing is nearer "
              "and 0 while the car overlaps something")
EGO_FRAME = "ego"
#: The reference frames the elements name.
FRAMES = {
    "target slot": ("origin at the target slot's centre, +u along the slot heading (from the aisle "
                    "into the slot), +w 90 deg counter-clockwise from +u"),
    "ego": "the car's own heading is 0, angles counter-clockwise positive",
    "world": ("x along the aisle (west to east), y across it (north +), headings counter-"
              "clockwise from +x"),
}


def victim_frame() -> list[Element]:
    """The elements of one victim frame, in order."""
    d = _vehicle_defaults()
    p = f"{POSITION_SCALE_M:g} m"
    elements = [
        ("u", "victim centre position along the target slot's heading", "m", TARGET_FRAME, p),
        ("w", "victim centre position across the target slot's heading", "m", TARGET_FRAME, p),
        ("cos_heading_error", "cos of (victim heading - target heading), the target heading "
         "being the slot heading for front (nose-in) parking and its opposite for rear",
         "1", "world", "1"),
        ("sin_heading_error", "sin of the same heading error (+ = victim turned counter-"
         "clockwise of the target)", "1", "world", "1"),
        ("speed", f"signed speed, negative when rolling backwards (vehicle.max_speed, "
         f"default {d['max_speed']:g} m/s)", "m/s", "ego",
         "vehicle.max_speed"),
        ("steer", f"front-wheel steering angle, + = left (vehicle.max_steer, default "
         f"{d['max_steer']:g} deg)", "rad", EGO_FRAME, "vehicle.max_steer"),
        ("reverse", "reverse gear engaged: 1, forward: 0", "flag", "-", "1"),
        ("alignment", "+1 park nose-in (front), -1 park reversing in (rear)", "flag", "-", "1"),
    ]
    step = 360.0 / N_RAYS
    for k in range(N_RAYS):
        elements.append((f"range_{k}", f"distance from the victim's centre to the nearest "
                         f"wall, parked car or adversary along the ray at {k * step:g} deg "
                         "counter-clockwise from the heading", "m", EGO_FRAME,
                         f"{RANGE_MAX_M:g} m"))
    return _with_bounds(elements, "victim")


def adversary_frame() -> list[Element]:
    """The elements of one adversary frame (paper eq. 1), in order."""
    p = f"{POSITION_SCALE_M:g} m"
    elements = [
        ("dist_victim_target", "distance from the victim's centre to the target slot centre",
         "m", "world", p),
        ("dist_adversary_victim", "distance between the adversary's and the victim's centres",
         "m", "world", p),
        ("u", "adversary centre along the target slot's heading", "m", TARGET_FRAME, p),
        ("w", "adversary centre across the target slot's heading", "m", TARGET_FRAME, p),
        ("cos_heading", "cos of (adversary heading - target slot heading)", "1",
         "target slot", "1"),
        ("sin_heading", "sin of (adversary heading - target slot heading)", "1",
         "target slot", "1"),
        ("accel_long", "longitudinal acceleration", "m/s^2", "ego",
         "adversary_vehicle.max_brake"),
        ("accel_lat", "lateral (centripetal) acceleration, + = left", "m/s^2", "ego",
         "adversary_vehicle.max_brake"),
        ("speed", "signed speed, negative when rolling backwards", "m/s", "ego",
         "adversary_vehicle.max_speed"),
        ("yaw_rate", "yaw rate, + = counter-clockwise", "rad/s", "world", "1"),
        ("reverse", "reverse gear engaged: 1, forward: 0", "flag", "-", "1"),
    ]
    return _with_bounds(elements, "adversary")


def _frame_bounds(role: Role) -> tuple[list[float], list[float]]:
    space = observation_space(role)
    size = VICTIM_FRAME if role == "victim" else ADVERSARY_FRAME
    return space.low[:size].tolist(), space.high[:size].tolist()


def _with_bounds(rows: list[tuple[str, str, str, str, str]], role: Role) -> list[Element]:
    low, high = _frame_bounds(role)
    if len(rows) != len(low):
        raise AssertionError(f"{role} contract lists {len(rows)} elements, the env's frame has "
                             f"{len(low)}")
    return [Element(i, name, meaning, unit, frame, scale, float(low[i]), float(high[i]))
            for i, (name, meaning, unit, frame, scale) in enumerate(rows)]


def observation_space(role: Role) -> Any:
    """The env's observation space of a role (a gymnasium Box)."""
    if role == "victim":
        return victim_observation_space()
    if role == "adversary":
        return adversary_observation_space()
    raise ValueError(f"unknown role {role!r}; known: {', '.join(ROLES)}")


def observation_shape(role: Role) -> tuple[int, ...]:
    """Shape of a role's observation: (N_FRAMES * frame size,)."""
    return (N_FRAMES * (VICTIM_FRAME if role == "victim" else ADVERSARY_FRAME),)


def action() -> list[ActionElement]:
    """The v1 action: four components, each in [-1, 1]."""
    d = _vehicle_defaults()
    return [
        ActionElement(0, "throttle", "throttle = max(a0, 0) of vehicle.max_accel (default "
                      f"{d['max_accel']:g} m/s^2), pushing in the engaged gear's direction; "
                      "a0 <= 0: no throttle", -1, 1),
        ActionElement(1, "brake", "brake = max(a1, 0) of vehicle.max_brake (default "
                      f"{d['max_brake']:g} m/s^2), one budget with rolling resistance and "
                      "throttle against the motion; never reverses the motion; a1 <= 0: no "
                      "brake (so the zero action coasts)", -1, 1),
        ActionElement(2, "steer", "target steering angle = a2 * vehicle.max_steer (default "
                      f"{d['max_steer']:g} deg), + = left / counter-clockwise, reached at most "
                      f"at vehicle.max_steer_rate (default {d['max_steer_rate']:g} deg/s)", -1, 1),
        ActionElement(3, "reverse", "reverse gear when a3 > 0, forward gear otherwise; each "
                      "change of gear is counted (reverse_changes)", -1, 1),
    ]


def contract(role: Role) -> dict[str, Any]:
    """The whole contract of a role as plain data (what ``advtest spec ROLE --json`` prints)."""
    if role not in ROLES:
        raise ValueError(f"unknown role {role!r}; known: {', '.join(ROLES)}")
    d = _vehicle_defaults()
    frame = victim_frame() if role == "victim" else adversary_frame()
    return {
        "role": role,
        "contract_version": CONTRACT_VERSION,
        "env_version": CONTRACT_VERSION,
        "observation": {
            "shape": list(observation_shape(role)),
            "dtype": "float32",
            "frames": N_FRAMES,
            "frame_size": len(frame),
            "stacking": (f"the last {N_FRAMES} frames flattened oldest first: element i of frame "
                         f"k (k = 0 oldest, {N_FRAMES - 1} newest) is at index k * {len(frame)} "
                         f"+ i; at reset every slot holds the first frame"),
            "clipping": "each element is clipped to [low, high] before the policy sees it",
            "notes": RANGE_NOTE if role == "victim" else "",
            "elements": [asdict(e) for e in frame],
        },
        "action": {
            "shape": [4],
            "dtype": "float32",
            "elements": [asdict(a) for a in action()],
            "out_of_range": "each component is clipped into [low, high]",
            "non_finite": "a NaN or infinite component ends the episode as policy_fault",
            "held": "the action is held for the whole control period",
        },
        "control": {
            "rate_hz": (f"the scenario's episode.control_hz (default {d['control_hz']:g}); one "
                        "policy call per control step, dt = 1 / control_hz"),
            "physics_substeps": (f"episode.physics_substeps (default "
                                 f"{d['physics_substeps']:g}) integration steps per control step"),
            "timeout_s": f"episode.timeout (default {d['timeout']:g} s)",
        },
        "predict": {
            "call": ("policy.predict(observations, state=None, episode_start=None, "
                     "deterministic=True) -> (actions, state)"),
            "batch": ("observations is a float32 array of shape (B,) + observation.shape with "
                      "B <= 16 episodes played in lockstep; actions must have shape (B, 4)"),
            "check": ("for a Python or ONNX policy, advtest calls predict once while loading, on "
                      "a batch of 2 observations (zeros clipped into the box), to check the "
                      "output shape before any episode runs"),
        },
        "episode_end": ("success (parked within the scenario's tolerances), victim_collision "
                        "(the victim touches anything), timeout, or policy_fault"),
        "frames": dict(FRAMES),
    }


def _text(role: Role) -> str:
    c = contract(role)
    o, a, ctl = c["observation"], c["action"], c["control"]
    lines = [f"advtest {role} contract, version {c['contract_version']} "
             f"(env version {c['env_version']})",
             "",
             f"observation: {o['dtype']} {tuple(o['shape'])} = {o['frames']} frames x "
             f"{o['frame_size']}",
             f"  {o['stacking']}", f"  {o['clipping']}"]
    if o["notes"]:
        lines.append(f"  {o['notes']}")
    for e in o["elements"]:
        lines.append(f"  [{e['index']:>2}] {e['name']:<22} {e['unit']:<6} /{e['scale']:<28} "
                     f"[{e['low']:g}, {e['high']:g}]  {e['meaning']}")
    lines += ["", f"action: {a['dtype']} {tuple(a['shape'])}"]
    for e in a["elements"]:
        lines.append(f"  [{e['index']}] {e['name']:<9} [{e['low']:g}, {e['high']:g}]  "
                     f"{e['mapping']}")
    lines += [f"  out of range: {a['out_of_range']}", f"  non-finite: {a['non_finite']}",
              f"  {a['held']}", "",
              f"control rate: {ctl['rate_hz']}", f"  {ctl['physics_substeps']}",
              f"  timeout: {ctl['timeout_s']}", "",
              f"predict: {c['predict']['call']}", f"  {c['predict']['batch']}",
              f"  {c['predict']['check']}", "", f"episode end: {c['episode_end']}", "", "frames:"]
    lines += [f"  {name}: {text}" for name, text in c["frames"].items()]
    return "\n".join(lines) + "\n"


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def markdown() -> str:
    """``docs/victim_contract.md``: both roles' contracts as Markdown."""
    out = ["# The policy contract (victim and adversary)", "",
           "Generated from `advtest/spec_contract.py` by `python -m advtest.spec_contract "
           "--markdown > docs/victim_contract.md`; do not edit by hand (a test checks that this "
           "page matches the code). The same content is printed by `advtest spec victim` and "
           "`advtest spec adversary`, and as JSON with `--json`.", ""]
    for role in ROLES:
        c = contract(role)
        o, a, ctl = c["observation"], c["action"], c["control"]
        out += [f"## {role.capitalize()}", "",
                f"Contract version {c['contract_version']} (env version {c['env_version']}).", "",
                f"### Observation: float32, shape ({o['shape'][0]},) = {o['frames']} frames x "
                f"{o['frame_size']}", "", f"{o['stacking'].capitalize()}; {o['clipping']}"
                + (f"; {o['notes']}." if o["notes"] else "."), "",
                "| index | name | meaning | unit | frame | scaled by | low | high |",
                "|---|---|---|---|---|---|---|---|"]
        for e in o["elements"]:
            out.append("| " + " | ".join(_md_cell(x) for x in (
                e["index"], f"`{e['name']}`", e["meaning"], e["unit"], e["frame"], e["scale"],
                f"{e['low']:g}", f"{e['high']:g}")) + " |")
        out += ["", "### Action: float32, shape (4,)", "",
                "| index | control | low | high | mapping |", "|---|---|---|---|---|"]
        for e in a["elements"]:
            out.append("| " + " | ".join(_md_cell(x) for x in (
                e["index"], e["name"], f"{e['low']:g}", f"{e['high']:g}", e["mapping"])) + " |")
        out += ["", f"- Out of range: {a['out_of_range']}.",
                f"- Non-finite: {a['non_finite']}.", f"- {a['held'].capitalize()}.", "",
                "### Control", "", f"- Rate: {ctl['rate_hz']}.",
                f"- Physics: {ctl['physics_substeps']}.", f"- Timeout: {ctl['timeout_s']}.",
                "", "### Predict", "", f"- `{c['predict']['call']}`",
                f"- {c['predict']['batch'].capitalize()}.",
                f"- {c['predict']['check'].capitalize()}.", "",
                f"Episode end: {c['episode_end']}.", "", "### Frames", ""]
        out += [f"- {name}: {text}." for name, text in c["frames"].items()]
        out.append("")
    return "\n".join(out)


def render(role: Role, *, as_json: bool = False) -> str:
    """The contract of ``role`` as printed by ``advtest spec`` (text, or JSON)."""
    return json.dumps(contract(role), indent=2) + "\n" if as_json else _text(role)


def main(argv: list[str] | None = None) -> int:
    """``python -m advtest.spec_contract [--markdown | ROLE [--json]]``."""
    parser = argparse.ArgumentParser(prog="python -m advtest.spec_contract")
    parser.add_argument("role", nargs="?", choices=ROLES, default="victim")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--markdown", action="store_true", help="the docs page, both roles")
    args = parser.parse_args(argv)
    sys.stdout.write(markdown() if args.markdown else render(args.role, as_json=args.json))
    return 0


if __name__ == "__main__":
    sys.exit(main())
