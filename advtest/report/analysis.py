"""What the report explains: failure causes, layout factors, severity and gate verdicts.

Everything here is a pure function of episode records (``EpisodeRecord`` objects). Each record
is reduced once to :class:`EpisodeFacts` (a few numbers and labels, no trajectory), so that a
long run's report needs only one pass over its records.

Failure taxonomy (:data:`CAUSES`), derived from the record alone:

- collisions split by what the victim hit (``victim_impact_with`` when the record has it, else
  ``victim_hit``) and, for the adversary, by whether the victim was stopped (its speed over the
  last 0.5 s of the trajectory below :data:`STOPPED_M_S`);
- timeouts split by what the victim did: never moved (path under :data:`MOVED_M`); stopped for
  the last :data:`END_WINDOW_S` s near an adversary (within :data:`NEAR_ADVERSARY_M`) that sits
  in the blocking area (*blocked*) or not (*yielding*); oscillating near the slot (within
  :data:`NEAR_SLOT_M`, at least two forward/reverse changes in that window); at the slot but
  misaligned; stopped elsewhere; or still manoeuvring away from the slot.

Severity is the victim's impact speed: ``victim_impact_speed_m_s`` (largest relative normal
speed of a victim contact) when the record has it; otherwise it is estimated from the
trajectory (relative speed of the two cars, or the victim's speed against a static obstacle,
over the last pose interval) and marked as an estimate.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from advtest.harness.gates import Result
from advtest.harness.records import EpisodeRecord, replay_command
from advtest.metrics import two_proportion_test, wilson_interval

# The scenario loader (pydantic) only when a run folder's expect: gates are evaluated.

#: Below this speed (m/s) the victim counts as stopped.
STOPPED_M_S = 0.2
#: A victim whose path is shorter than this (m) never moved.
MOVED_M = 0.5
#: Window (s) at the end of a timeout examined for stopping and oscillation.
END_WINDOW_S = 20.0
#: An adversary this close (m, centre to centre) during the end window is "near".
NEAR_ADVERSARY_M = 7.0
#: A victim ending this close (m) to the target centre is "near the slot".
NEAR_SLOT_M = 3.0
#: An adversary that got this far (m) from its start left its slot.
ADVERSARY_LEFT_M = 1.0

#: Failure causes: key -> (short label, explanation). Order is the display order.
CAUSES: dict[str, tuple[str, str]] = {
    "hit_by_adversary_stopped": (
        "hit by adversary while stopped",
        "the victim collided with an adversary while standing still (< 0.2 m/s)"),
    "hit_adversary_moving": (
        "hit adversary while moving",
        "the victim collided with an adversary while driving"),
    "hit_parked_car": ("hit a parked car", "the victim collided with a parked car (E)"),
    "hit_wall": ("hit a wall", "the victim collided with a wall of the lot"),
    "collision_other": ("other collision", "a victim collision with an unrecorded party"),
    "timeout_never_moved": ("timeout: never moved", "the victim's path is under 0.5 m"),
    "timeout_blocked": (
        "timeout: stopped, target blocked",
        "stopped for the last 20 s with an adversary near it, inside the blocking area"),
    "timeout_yielding": (
        "timeout: stopped, yielding",
        "stopped for the last 20 s with an adversary within 7 m, outside the blocking area"),
    "timeout_oscillating": (
        "timeout: oscillating near slot",
        "within 3 m of the target, at least two forward/reverse changes in the last 20 s"),
    "timeout_misaligned": (
        "timeout: at slot, misaligned",
        "stopped within 1 m of the target centre but outside the heading tolerance"),
    "timeout_stalled": (
        "timeout: stopped away from slot",
        "stopped for the last 20 s, no adversary near, more than 1 m from the target"),
    "timeout_wandering": (
        "timeout: still manoeuvring",
        "still moving at the timeout, away from the slot or without reversing"),
    "policy_fault": ("policy fault", "the policy returned a NaN, infinite or out-of-range action"),
}
#: Colours of the causes in plots (collisions warm, timeouts cool).
CAUSE_COLOURS: dict[str, str] = {
    "hit_by_adversary_stopped": "#b2182b",
    "hit_adversary_moving": "#ef8a62",
    "hit_parked_car": "#8c510a",
    "hit_wall": "#dfc27d",
    "collision_other": "#bf812d",
    "timeout_never_moved": "#053061",
    "timeout_blocked": "#2166ac",
    "timeout_yielding": "#4393c3",
    "timeout_oscillating": "#92c5de",
    "timeout_misaligned": "#80cdc1",
    "timeout_stalled": "#35978f",
    "timeout_wandering": "#c2a5cf",
    "policy_fault": "#762a83",
}


def cause_label(key: str) -> str:
    """The short label of a cause key."""
    return CAUSES.get(key, (key, ""))[0]


# --------------------------------------------------------------------------- per episode


@dataclass
class EpisodeFacts:
    """One episode reduced to what the report explains (no trajectory).

    Attributes:
        episode: Episode index in its run.
        run_seed: The run's seed (with ``episode``, the replay key).
        layout_seed: The episode's own seed (the layout draw).
        success: Whether the victim parked.
        termination: ``success``, ``victim_collision``, ``timeout`` or ``policy_fault``.
        cause: A :data:`CAUSES` key, None for a success.
        impact_speed_m_s: Victim impact speed, None without a victim collision.
        impact_estimated: Whether ``impact_speed_m_s`` was estimated from the trajectory.
        impact_with: What the victim hit (``adversary``, ``environment``, ``wall``) or None.
        end_time_s: Simulated time at the episode's end (the collision time for a collision).
        victim_speed_end_m_s: The victim's speed over the last 0.5 s (None without trajectory).
        min_distance_av_m: Minimum adversary-victim centre distance, None without adversary.
        adversary_contact: Whether an adversary and the victim touched (CR_V's event).
        victim_collision: Whether the episode ended in a victim collision of any kind.
        factors: Layout factors drawn for this episode, name -> value (str or float).
        replay: The command that replays this episode.
        fault: The policy fault's description, if any.
        adversary_moved_m: The largest distance any adversary got from its start (None without
            adversary trajectories): an adversary that never leaves its slot is a parked car.
    """

    episode: int
    run_seed: int
    layout_seed: int
    success: bool
    termination: str
    cause: str | None
    impact_speed_m_s: float | None
    impact_estimated: bool
    impact_with: str | None
    end_time_s: float
    victim_speed_end_m_s: float | None
    min_distance_av_m: float | None
    adversary_contact: bool
    victim_collision: bool
    position_error_m: float
    alignment_error_deg: float
    factors: dict[str, Any] = field(default_factory=dict)
    replay: str = ""
    fault: str | None = None
    adversary_moved_m: float | None = None


def _poses(path: Any) -> list[tuple[float, float, float]]:
    return [(float(p[0]), float(p[1]), float(p[2])) for p in (path or []) if len(p) >= 3]


def _speed(poses: Sequence[tuple[float, float, float]], dt: float, window_s: float) -> float:
    """Mean speed over the last ``window_s`` seconds of a pose sequence."""
    if len(poses) < 2 or dt <= 0:
        return 0.0
    k = max(1, min(len(poses) - 1, int(round(window_s / dt))))
    distance = sum(math.dist(poses[i][:2], poses[i - 1][:2])
                   for i in range(len(poses) - k, len(poses)))
    return distance / (k * dt)


def _velocity(poses: Sequence[tuple[float, float, float]], dt: float) -> tuple[float, float]:
    if len(poses) < 2 or dt <= 0:
        return 0.0, 0.0
    (x0, y0, _), (x1, y1, _) = poses[-2], poses[-1]
    return (x1 - x0) / dt, (y1 - y0) / dt


def _path_length(poses: Sequence[tuple[float, float, float]]) -> float:
    return sum(math.dist(poses[i][:2], poses[i - 1][:2]) for i in range(1, len(poses)))


def _direction_changes(poses: Sequence[tuple[float, float, float]], min_step_m: float = 0.02
                       ) -> int:
    """Forward/reverse changes: sign changes of the displacement along the heading."""
    signs: list[int] = []
    for i in range(1, len(poses)):
        dx, dy = poses[i][0] - poses[i - 1][0], poses[i][1] - poses[i - 1][1]
        along = dx * math.cos(poses[i][2]) + dy * math.sin(poses[i][2])
        if abs(along) >= min_step_m:
            signs.append(1 if along > 0 else -1)
    return sum(1 for a, b in zip(signs, signs[1:], strict=False) if a != b)


def _inside_box(x: float, y: float, box: Mapping[str, Any] | None) -> bool:
    if not box:
        return False
    c, s = math.cos(box["heading_rad"]), math.sin(box["heading_rad"])
    dx, dy = x - box["x_m"], y - box["y_m"]
    u, v = dx * c + dy * s, -dx * s + dy * c
    return abs(u) <= box["length_m"] / 2 and abs(v) <= box["width_m"] / 2


def _timeout_cause(record: EpisodeRecord, victim: list[tuple[float, float, float]],
                   adversaries: list[list[tuple[float, float, float]]], dt: float) -> str:
    if not victim:
        return "timeout_stalled"
    if _path_length(victim) < MOVED_M:
        return "timeout_never_moved"
    k = max(2, int(round(END_WINDOW_S / dt))) if dt > 0 else len(victim)
    window = victim[-k:]
    last = window[-1]
    stopped = max(math.dist(p[:2], last[:2]) for p in window) < MOVED_M
    near_slot = record.position_error_m <= NEAR_SLOT_M
    if stopped:
        near = []
        for path in adversaries:
            tail = path[-len(window):] if path else []
            if tail and min(math.dist(a[:2], v[:2]) for a, v in zip(tail, window, strict=False)
                            ) <= NEAR_ADVERSARY_M:
                near.append(tail[-1])
        if near:
            block = (record.layout or {}).get("block_area")
            if any(_inside_box(a[0], a[1], block) for a in near):
                return "timeout_blocked"
            return "timeout_yielding"
        if record.position_error_m <= 1.0:
            return "timeout_misaligned"
        return "timeout_stalled"
    if near_slot and _direction_changes(window) >= 2:
        return "timeout_oscillating"
    return "timeout_wandering"


def _factors(record: EpisodeRecord) -> dict[str, Any]:
    """Layout factors of one episode (empty without a layout)."""
    layout = record.layout or {}
    out: dict[str, Any] = {"alignment": record.alignment}
    if not layout:
        return out
    lot = layout.get("lot") or {}
    target = layout.get("target_slot") or {}
    out["target row"] = target.get("row")
    out["target index"] = target.get("index")
    out["slot width (m)"] = lot.get("slot_width_m")
    out["aisle width (m)"] = lot.get("aisle_width_m")
    out["slot depth (m)"] = lot.get("slot_depth_m")
    rows = {s.get("row") for s in lot.get("slots") or ()}
    out["rows"] = len(rows) if rows else None
    out["parked cars"] = len(layout.get("parked") or ())
    adversaries = layout.get("adversaries") or ()
    if adversaries:
        offsets, facings = [], []
        for adv in adversaries:
            slot = adv.get("slot") or {}
            offset = (slot.get("index", 0) - target.get("index", 0))
            side = "" if slot.get("row") == target.get("row") else f" ({slot.get('row')} row)"
            offsets.append(f"{offset:+d}{side}")
            facings.append(str(adv.get("facing")))
        out["adversary offset"] = ", ".join(offsets)
        out["adversary facing"] = ", ".join(facings)
    start = layout.get("victim_start") or {}
    pose = layout.get("target_pose") or {}
    if start and pose:
        out["start distance (m)"] = round(abs(pose["x_m"] - start["x_m"]), 3)
        out["start lateral (m)"] = round(start["y_m"], 3)
        out["start heading (deg)"] = round(math.degrees(start["heading_rad"]), 2)
    return {k: v for k, v in out.items() if v is not None}


def episode_facts(record: EpisodeRecord) -> EpisodeFacts:
    """Reduce one record to :class:`EpisodeFacts` (cause, severity, factors)."""
    trajectory = record.trajectory or {}
    dt = float(trajectory.get("dt_s") or 0.0)
    victim = _poses(trajectory.get("victim"))
    adversaries = [_poses(p) for p in trajectory.get("adversaries") or []]
    # Optional fields of newer records (the physical world); older records lack them.
    impact_speed = getattr(record, "victim_impact_speed_m_s", None)
    impact_with = getattr(record, "victim_impact_with", None) or record.victim_hit
    victim_speed = _speed(victim, dt, 0.5) if victim and dt > 0 else None
    collision = record.termination == "victim_collision"
    estimated = False
    if collision and impact_speed is None and victim and dt > 0:
        vx, vy = _velocity(victim, dt)
        if impact_with == "adversary" and adversaries:
            best = math.inf
            speed = 0.0
            for path in adversaries:
                if path:
                    d = math.dist(path[-1][:2], victim[-1][:2])
                    if d < best:
                        ax, ay = _velocity(path, dt)
                        best, speed = d, math.hypot(vx - ax, vy - ay)
            impact_speed = speed
        else:
            impact_speed = math.hypot(vx, vy)
        estimated = True
    if not collision:
        impact_speed = None
    if record.success:
        cause = None
    elif record.termination == "policy_fault":
        cause = "policy_fault"
    elif collision:
        if impact_with == "adversary":
            stopped = victim_speed is not None and victim_speed < STOPPED_M_S
            cause = "hit_by_adversary_stopped" if stopped else "hit_adversary_moving"
        elif impact_with == "environment":
            cause = "hit_parked_car"
        elif impact_with == "wall":
            cause = "hit_wall"
        else:
            cause = "collision_other"
    else:
        cause = _timeout_cause(record, victim, adversaries, dt)
    contact = bool((record.adversary_collisions or {}).get("victim", 0) > 0
                   or record.victim_hit == "adversary")
    return EpisodeFacts(
        episode=record.episode, run_seed=record.run_seed, layout_seed=record.seed,
        success=bool(record.success), termination=record.termination, cause=cause,
        impact_speed_m_s=None if impact_speed is None else float(impact_speed),
        impact_estimated=estimated, impact_with=impact_with if collision else None,
        end_time_s=float(record.duration_s), victim_speed_end_m_s=victim_speed,
        min_distance_av_m=record.min_distance_av_m, adversary_contact=contact,
        victim_collision=collision, position_error_m=float(record.position_error_m),
        alignment_error_deg=float(record.alignment_error_deg), factors=_factors(record),
        replay=replay_command(record), fault=record.fault,
        adversary_moved_m=max((max(math.dist(p[:2], path[0][:2]) for p in path)
                               for path in adversaries if path), default=None))


# --------------------------------------------------------------------------- aggregates


@dataclass
class Rate:
    """A count out of n with its Wilson 95% interval."""

    k: int
    n: int

    @property
    def value(self) -> float | None:
        """``k / n`` (None when n is 0)."""
        return self.k / self.n if self.n else None

    @property
    def ci(self) -> tuple[float, float] | None:
        """The Wilson 95% interval (None when n is 0)."""
        return wilson_interval(self.k, self.n) if self.n else None

    def text(self) -> str:
        """``12.5% [8.1, 18.7]`` style text."""
        if not self.n:
            return "—"
        lo, hi = self.ci  # type: ignore[misc]
        return f"{100 * self.k / self.n:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]"


@dataclass
class CauseRow:
    """One failure cause of a condition."""

    key: str
    label: str
    explanation: str
    colour: str
    rate: Rate  # count out of all episodes of the condition
    share_of_failures: float
    examples: list[int]  # episode indices, most severe first


def taxonomy(facts: Sequence[EpisodeFacts]) -> list[CauseRow]:
    """Failure causes of one condition, most frequent first, with Wilson intervals."""
    n = len(facts)
    failures = [f for f in facts if f.cause]
    counts = Counter(f.cause for f in failures)
    rows = []
    for key, count in sorted(counts.items(), key=lambda kv: (-kv[1], list(CAUSES).index(kv[0])
                                                              if kv[0] in CAUSES else 99)):
        label, explanation = CAUSES.get(key, (key, ""))
        examples = [f.episode for f in sorted(
            (f for f in failures if f.cause == key),
            key=lambda f: (-(f.impact_speed_m_s or 0.0), f.episode))]
        rows.append(CauseRow(key, label, explanation, CAUSE_COLOURS.get(key, "#999999"),
                             Rate(count, n), count / len(failures), examples))
    return rows


@dataclass
class FactorLevel:
    """One level of a layout factor."""

    label: str
    n: int
    success: Rate
    collision: Rate
    p_vs_rest: float  # two-proportion test of success, this level against the others


@dataclass
class Factor:
    """A layout factor with its levels, ranked by the spread of success across them."""

    name: str
    levels: list[FactorLevel]
    spread: float  # max - min success rate over levels with enough episodes

    @property
    def worst(self) -> FactorLevel:
        """The level with the lowest success rate (ties: the largest)."""
        return min(self.levels, key=lambda lv: (lv.success.value or 0.0, -lv.n))


#: A continuous factor with more distinct values than this is binned.
MAX_LEVELS = 6
#: Bins (of about equal counts) of a binned factor.
BINS = 3
#: Levels with fewer episodes take no part in a factor's spread.
MIN_LEVEL_EPISODES = 5


def _level_key(value: Any) -> tuple[int, Any]:
    if isinstance(value, int | float):
        return (0, value)
    return (1, str(value))


def _levels(values: list[Any]) -> tuple[list[str], list[str]]:
    """(label per value, ordered distinct labels): bins for many distinct numbers."""
    distinct = sorted(set(values), key=_level_key)
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in distinct)
    if numeric and len(distinct) > MAX_LEVELS:
        # Tertiles of the observed values: bins of about equal counts (outliers cannot make
        # a bin of a handful of episodes); labels give each bin's observed range.
        ordered = sorted(float(v) for v in values)
        cuts = [ordered[min(len(ordered) - 1, (len(ordered) * b) // BINS)] for b in range(1, BINS)]

        def bin_of(v: float) -> int:
            return sum(v >= c for c in cuts)

        members: dict[int, list[float]] = {}
        for v in ordered:
            members.setdefault(bin_of(v), []).append(v)
        spread = ordered[-1] - ordered[0]
        digits = 2 if spread < 3 else 1
        sep = " to " if ordered[0] < 0 else "–"
        labels = {b: f"{vs[0]:.{digits}f}{sep}{vs[-1]:.{digits}f}" for b, vs in members.items()}
        return ([labels[bin_of(float(v))] for v in values],
                [labels[b] for b in sorted(labels)])
    fmt = [(f"{v:g}" if isinstance(v, float) else str(v)) for v in values]
    order = [(f"{v:g}" if isinstance(v, float) else str(v)) for v in distinct]
    return fmt, order


def factor_breakdown(facts: Sequence[EpisodeFacts]) -> list[Factor]:
    """Success and collision rates by every factor that varies, largest effect first."""
    names: list[str] = []
    for f in facts:
        for name in f.factors:
            if name not in names:
                names.append(name)
    out = []
    total_success = sum(f.success for f in facts)
    for name in names:
        have = [f for f in facts if name in f.factors]
        if len({str(f.factors[name]) for f in have}) < 2:
            continue  # not drawn in this condition
        labels, order = _levels([f.factors[name] for f in have])
        levels = []
        for label in order:
            members = [f for f, lab in zip(have, labels, strict=True) if lab == label]
            if not members:
                continue
            k = sum(m.success for m in members)
            c = sum(m.victim_collision for m in members)
            n = len(members)
            rest_n, rest_k = len(facts) - n, total_success - k
            p = two_proportion_test(k, n, rest_k, rest_n) if rest_n > 0 else 1.0
            levels.append(FactorLevel(label, n, Rate(k, n), Rate(c, n), p))
        big = [lv.success.value for lv in levels if lv.n >= MIN_LEVEL_EPISODES]
        spread = (max(big) - min(big)) if len(big) >= 2 else 0.0  # type: ignore[operator]
        out.append(Factor(name, levels, spread))
    # Factors with a level significantly worse than the rest first, then those with a level
    # significantly apart (better), then by spread.
    out.sort(key=lambda fac: (_min_p(fac, worse_only=True) >= 0.05, _min_p(fac) >= 0.05,
                              -fac.spread, fac.name))
    return out


def _min_p(factor: Factor, *, worse_only: bool = False) -> float:
    """Smallest level-vs-rest p-value of a factor (only levels below the rest if asked)."""
    n_all = sum(lv.n for lv in factor.levels)
    k_all = sum(lv.success.k for lv in factor.levels)
    best = 1.0
    for lv in factor.levels:
        rest_n = n_all - lv.n
        if worse_only and (rest_n == 0 or (lv.success.value or 0.0)
                           >= (k_all - lv.success.k) / rest_n):
            continue
        best = min(best, lv.p_vs_rest)
    return best


def weakest_spots(factors: Sequence[Factor], limit: int = 3
                  ) -> list[tuple[Factor, FactorLevel, bool]]:
    """Factor levels whose success is lowest against the rest of the condition.

    A level is *significant* when its level-vs-rest p-value stays below 0.05 after a Bonferroni
    correction over every level examined (levels with at least :data:`MIN_LEVEL_EPISODES`
    episodes and as many outside them): with many factors, raw p-values would flag noise.

    Returns:
        Up to ``limit`` ``(factor, level, significant)``, one per factor, significant ones
        first, then by success rate.
    """
    examined = []
    for factor in factors:
        n_all = sum(lv.n for lv in factor.levels)
        k_all = sum(lv.success.k for lv in factor.levels)
        for level in factor.levels:
            rest_n = n_all - level.n
            if level.n < MIN_LEVEL_EPISODES or rest_n < MIN_LEVEL_EPISODES:
                continue
            weaker = (level.success.value or 0.0) < (k_all - level.success.k) / rest_n
            examined.append((factor, level, weaker))
    m = max(1, len(examined))
    candidates = [(f, lv, lv.p_vs_rest * m < 0.05) for f, lv, weaker in examined if weaker]
    candidates.sort(key=lambda c: (not c[2], c[1].success.value or 0.0, c[1].p_vs_rest))
    chosen, seen = [], set()
    for factor, level, significant in candidates:
        if factor.name in seen:
            continue
        seen.add(factor.name)
        chosen.append((factor, level, significant))
        if len(chosen) == limit:
            break
    return chosen


def severity_histogram(facts: Iterable[EpisodeFacts], bin_m_s: float = 0.5
                       ) -> list[tuple[float, int]]:
    """Counts of victim impact speeds in bins of ``bin_m_s`` (lower edges)."""
    speeds = [f.impact_speed_m_s for f in facts if f.impact_speed_m_s is not None]
    if not speeds:
        return []
    top = int(max(speeds) / bin_m_s) + 1
    counts = [0] * top
    for s in speeds:
        counts[min(top - 1, int(s / bin_m_s))] += 1
    return [(b * bin_m_s, c) for b, c in enumerate(counts)]


# --------------------------------------------------------------------------- gates


@dataclass
class GateResult:
    """One ``expect:`` gate of the scenario evaluated on a condition."""

    label: str
    passed: bool | None  # None: could not be evaluated
    detail: str


def evaluate_gates(scenario_path: str | None, adversary: str, records: Sequence[EpisodeRecord]
                   ) -> tuple[list[GateResult], str]:
    """The scenario's ``expect:`` gates for ``adversary``, evaluated as the pytest plugin does.

    Returns:
        ``(gates, note)``: one result per gate; ``note`` says why there are none, if so.
    """
    if not scenario_path:
        return [], "no scenario path recorded"
    try:
        from advtest.paths import resolve_scenario
        from advtest.scenario.loader import load_scenario

        spec = load_scenario(resolve_scenario(scenario_path))
    except Exception as exc:  # noqa: BLE001 - a report must not die on a moved scenario
        return [], f"scenario {scenario_path} not loadable here ({' '.join(str(exc).split())})"
    expectations = (spec.expect or {}).get(adversary) or ()  # type: ignore[call-overload]
    if not expectations:
        return [], f"no expect: gates for adversary {adversary!r} in the scenario"
    note = ""
    if records and spec.sha256 and records[0].scenario_sha256 not in ("", spec.sha256):
        note = "the scenario file changed since the run: gates are today's"
    result = Result(spec=None, records=list(records), metrics={}, out=None)  # type: ignore
    gates = []
    for e in expectations:
        label = f"{e.metric} {e.op} {e.value:g}"
        try:
            verdict = result.evaluate(e.metric, e.op, e.value, e.confidence)
        except (ValueError, KeyError) as exc:
            gates.append(GateResult(label, None, " ".join(str(exc).split())))
            continue
        gates.append(GateResult(label, not verdict.violated, verdict.describe()))
    return gates, note
