"""A privileged planning teacher: hybrid A* with Reeds-Shepp shots, tracked within the limits.

``PlannerTeacher`` reads the whole ``Match`` (lot, walls, parked cars, adversaries, target pose
and the victim's exact state). Once per episode, and again when it is blocked or off its path,
it plans a collision-free path of the victim's rear axle to the target pose:

- **collision model**: the car's footprint (rectangle, inflated by ``margin_m``) against every
  wall, parked car and adversary (at its pose when planning) as oriented rectangles, by the
  separating-axis test, vectorised over many poses at once (``Obstacles.collides``);
- **search**: hybrid A* over (x, y, heading) cells, forward and reverse arcs of five curvatures,
  costs for reversing, gear changes and steering; heuristic: the obstacle-aware 2D distance to
  the goal (``scipy.sparse.csgraph.dijkstra`` on a 0.5 m grid);
- **analytic expansion**: from nodes near the goal, every Reeds-Shepp path (``rsplan``) to the
  target (and to a pose 1.5 m before it, followed by a straight "runway" in) is tried, cheapest
  first by the same costs; the first collision-free one completes the plan. Multi-point
  manoeuvres come out of the search where one arc does not fit (the 6 m aisle, tight slots).

The path is tracked leg by leg (a leg is a run in one gear): steering is the path's curvature
previewed by the steering lag plus feedback on the lateral and heading errors (a linear law on
the kinematic bicycle in the travel direction, so the same law serves forward and reverse);
speed follows a profile that respects the braking and steering-rate limits and stops at each
cusp, where the teacher waits until the wheels are turned for the next leg. A moving adversary
is yielded to exactly as ``CautiousTeacher`` does (its ``threat()`` rule and settle time), and
the path is replanned around the adversary's new pose once it has settled.

Like the other teachers it is privileged: its labels are targets for a student that sees only
the stacked observation, not a policy to deploy. See ``docs/teacher.md`` for its figures.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rsplan import planner as rs_planner
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from advtest.agents.teacher import CautiousTeacher
from advtest.scenario.layout import Box, Layout, Pose, VehicleParams
from advtest.sim.vehicle import wrap_angle
from advtest.spaces import from_controls

_TWO_PI = 2.0 * math.pi


# -- collision checking ----------------------------------------------------------------------
class Obstacles:
    """Oriented rectangles the car must not touch, checked against many car poses at once.

    Args:
        boxes: The obstacles (walls, parked cars, adversaries).
        vehicle: The car whose footprint is checked (rear-axle poses).
    """

    def __init__(self, boxes: list[Box], vehicle: VehicleParams) -> None:
        if not boxes:
            raise ValueError("Obstacles needs at least one box (the lot's walls)")
        self.boxes = list(boxes)
        self.vehicle = vehicle
        self._c = np.array([(b.x_m, b.y_m) for b in boxes], dtype=np.float64)
        self._hl = np.array([b.length_m / 2.0 for b in boxes])
        self._hw = np.array([b.width_m / 2.0 for b in boxes])
        self._u = np.array([(math.cos(b.heading_rad), math.sin(b.heading_rad)) for b in boxes])
        self._v = np.stack((-self._u[:, 1], self._u[:, 0]), axis=1)
        self._radius = np.hypot(self._hl, self._hw)
        # Car box in its rear-axle frame: centre ``d`` ahead of the axle.
        self._d = vehicle.rear_axle_to_centre_m

    @classmethod
    def from_layout(cls, layout: Layout, adversaries: list[Pose] | None = None) -> Obstacles:
        """Walls, parked cars and adversaries (at ``adversaries`` or their start poses)."""
        vp, ap = layout.victim_params, layout.adversary_params
        boxes = list(layout.lot.walls)
        boxes += [Box(p.x_m, p.y_m, vp.length_m, vp.width_m, p.heading_rad) for p in layout.parked]
        poses = adversaries if adversaries is not None else [a.pose for a in layout.adversaries]
        boxes += [Box(p.x_m, p.y_m, ap.length_m, ap.width_m, p.heading_rad) for p in poses]
        return cls(boxes, layout.victim_params)

    def collides(self, x: np.ndarray, y: np.ndarray, heading: np.ndarray,
                 margin_m: float = 0.0) -> np.ndarray:
        """For each rear-axle pose, whether the footprint grown by ``margin_m`` touches a box.

        Args:
            x: Rear-axle x [m], any shape (broadcast with ``y`` and ``heading``).
            y: Rear-axle y [m].
            heading: Heading [rad].
            margin_m: Clearance added to the car's half length and half width.

        Returns:
            A boolean array of the poses' shape.
        """
        x, y, heading = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float),
                                            np.asarray(heading, float))
        shape = x.shape
        c, s = np.cos(heading).ravel(), np.sin(heading).ravel()
        cx = x.ravel() + self._d * c
        cy = y.ravel() + self._d * s
        hl = self.vehicle.length_m / 2.0 + margin_m
        hw = self.vehicle.width_m / 2.0 + margin_m
        dx = self._c[None, :, 0] - cx[:, None]
        dy = self._c[None, :, 1] - cy[:, None]
        near = np.hypot(dx, dy) < self._radius[None, :] + math.hypot(hl, hw)
        if not near.any():
            return np.zeros(shape, dtype=bool)
        ux, uy = self._u[:, 0][None, :], self._u[:, 1][None, :]
        vx, vy = self._v[:, 0][None, :], self._v[:, 1][None, :]
        c2, s2 = c[:, None], s[:, None]
        au_bu = np.abs(c2 * ux + s2 * uy)
        au_bv = np.abs(c2 * vx + s2 * vy)
        av_bu = np.abs(-s2 * ux + c2 * uy)
        av_bv = np.abs(-s2 * vx + c2 * vy)
        hlb, hwb = self._hl[None, :], self._hw[None, :]
        sep = np.abs(dx * c2 + dy * s2) > hl + hlb * au_bu + hwb * au_bv
        sep |= np.abs(-dx * s2 + dy * c2) > hw + hlb * av_bu + hwb * av_bv
        sep |= np.abs(dx * ux + dy * uy) > hlb + hl * au_bu + hw * av_bu
        sep |= np.abs(dx * vx + dy * vy) > hwb + hl * au_bv + hw * av_bv
        return ((~sep) & near).any(axis=1).reshape(shape)


# -- paths -------------------------------------------------------------------------------------
@dataclass
class Leg:
    """A run of the path in one gear: rear-axle samples and their steering curvature."""

    direction: int  # +1 forward, -1 reverse
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray  # steering curvature tan(delta)/wheelbase [1/m], + = left
    s: np.ndarray = field(init=False)  # distance travelled from the leg's start [m]

    def __post_init__(self) -> None:
        self.s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(self.x), np.diff(self.y)))))

    @property
    def length(self) -> float:
        """Length of the leg [m]."""
        return float(self.s[-1])


def arc_samples(x0: float, y0: float, h0: float, direction: int, curvature: float,
                distances: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rear-axle poses after driving ``distances`` [m] on one arc (exact bicycle geometry)."""
    h = h0 + direction * curvature * distances
    if abs(curvature) < 1e-9:
        return (x0 + direction * distances * math.cos(h0),
                y0 + direction * distances * math.sin(h0), h)
    return (x0 + (np.sin(h) - math.sin(h0)) / curvature,
            y0 - (np.cos(h) - math.cos(h0)) / curvature, h)


def _sample_pieces(start: tuple[float, float, float], pieces: list[tuple[int, float, float]],
                   step_m: float) -> list[Leg]:
    """Legs from ``(direction, curvature, length)`` pieces driven from ``start``."""
    x, y, h = start
    legs: list[Leg] = []
    cur: list[list[float]] | None = None
    cur_dir = 0
    for direction, kappa, length in pieces:
        if length <= 1e-6:
            continue
        n = max(2, int(math.ceil(length / step_m)) + 1)
        t = np.linspace(0.0, length, n)
        xs, ys, hs = arc_samples(x, y, h, direction, kappa, t)
        if cur is None or direction != cur_dir:
            if cur is not None:
                legs.append(Leg(cur_dir, *map(np.array, cur)))
            cur = [[x], [y], [h], [kappa]]
            cur_dir = direction
        cur[0].extend(xs[1:])
        cur[1].extend(ys[1:])
        cur[2].extend(hs[1:])
        cur[3].extend([kappa] * (n - 1))
        x, y, h = float(xs[-1]), float(ys[-1]), float(hs[-1])
    if cur is not None:
        legs.append(Leg(cur_dir, *map(np.array, cur)))
    return legs


@dataclass(frozen=True)
class PlannerConfig:
    """Hybrid A* settings (lengths in metres, angles in radians).

    Attributes:
        margins_m: Footprint clearances tried in turn (the next one when planning fails); those
            that the start or goal pose itself violates are skipped.
        turn_radius_m: Smallest radius planned (None: 5% above the car's minimum radius).
        xy_res_m: Cell size of the search.
        yaw_bins: Heading cells per turn.
        step_m: Arc length of one search primitive.
        sample_m: Spacing of the collision samples along a primitive or shot.
        reverse_cost: Cost factor of reverse driving.
        switch_cost: Cost of one gear change [m-equivalent].
        steer_cost: Cost per metre of full-lock steering.
        steer_change_cost: Cost of a full-lock change of the steering between primitives.
        heuristic_weight: Weight of the heuristic (above 1: faster, less optimal).
        max_expansions: Nodes expanded per margin (half backward, half forward).
        max_total_expansions: Nodes expanded by one planning call over all margins, so that a
            blocked replan costs at most a few hundred milliseconds.
        shot_within_m: Reeds-Shepp shots are tried from nodes this close to the goal (2D).
        runway_m: Length of the straight run into the slot that shots prefer.
    """

    margins_m: tuple[float, ...] = (0.2, 0.12, 0.06, 0.02, 0.0)
    turn_radius_m: float | None = None
    xy_res_m: float = 0.3
    yaw_bins: int = 72
    step_m: float = 0.75
    sample_m: float = 0.2
    reverse_cost: float = 1.5
    switch_cost: float = 4.0
    steer_cost: float = 0.2
    steer_change_cost: float = 0.6
    heuristic_weight: float = 1.6
    max_expansions: int = 6000
    max_total_expansions: int = 3000
    shot_within_m: float = 16.0
    runway_m: float = 1.5


class PlanningError(RuntimeError):
    """No collision-free path was found."""


@dataclass
class Plan:
    """A planned path: its legs, the margin it was planned with and the search effort."""

    legs: list[Leg]
    margin_m: float
    expansions: int


class HybridAStar:
    """Hybrid A* with Reeds-Shepp analytic expansion over ``Obstacles`` in a lot.

    Args:
        obstacles: What to avoid.
        bounds_m: The lot's (xmin, ymin, xmax, ymax).
        config: Search settings.
    """

    def __init__(self, obstacles: Obstacles, bounds_m: tuple[float, float, float, float],
                 config: PlannerConfig | None = None) -> None:
        self.obs = obstacles
        self.bounds = bounds_m
        self.cfg = config or PlannerConfig()
        v = obstacles.vehicle
        r_min = v.wheelbase_m / math.tan(v.max_steer_rad)
        self.radius = self.cfg.turn_radius_m or 1.05 * r_min
        k = 1.0 / self.radius
        self._prims = [(d, f * k) for d in (1, -1) for f in (-1.0, -0.5, 0.0, 0.5, 1.0)]
        n = max(2, int(math.ceil(self.cfg.step_m / self.cfg.sample_m)))
        self._t = np.linspace(self.cfg.step_m / n, self.cfg.step_m, n)

    # -- heuristic --------------------------------------------------------------------------
    def _distance_map(self, gx: float, gy: float, res: float = 0.5) -> None:
        xmin, ymin, xmax, ymax = self.bounds
        nx = int(math.ceil((xmax - xmin) / res)) + 1
        ny = int(math.ceil((ymax - ymin) / res)) + 1
        xs = xmin + res * np.arange(nx)
        ys = ymin + res * np.arange(ny)
        px, py = np.meshgrid(xs, ys, indexing="ij")
        free = np.ones((nx, ny), dtype=bool)
        o = self.obs
        for i in range(len(o.boxes)):
            dx, dy = px - o._c[i, 0], py - o._c[i, 1]
            along = np.abs(dx * o._u[i, 0] + dy * o._u[i, 1])
            across = np.abs(dx * o._v[i, 0] + dy * o._v[i, 1])
            free &= ~((along < o._hl[i] + 0.35) & (across < o._hw[i] + 0.35))
        idx = np.arange(nx * ny).reshape(nx, ny)
        rows, cols, wts = [], [], []
        for ddx, ddy in ((1, 0), (0, 1), (1, 1), (1, -1)):
            a = idx[max(0, -ddx):nx - max(0, ddx), max(0, -ddy):ny - max(0, ddy)]
            b = idx[max(0, ddx):nx - max(0, -ddx) or None, max(0, ddy):ny - max(0, -ddy) or None]
            fa = free.ravel()[a.ravel()] & free.ravel()[b.ravel()]
            rows.append(a.ravel()[fa])
            cols.append(b.ravel()[fa])
            wts.append(np.full(int(fa.sum()), res * math.hypot(ddx, ddy)))
        r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
        graph = coo_matrix((w, (r, c)), shape=(nx * ny, nx * ny)).tocsr()
        gi = int(round((gx - xmin) / res)), int(round((gy - ymin) / res))
        gi = min(max(gi[0], 0), nx - 1), min(max(gi[1], 0), ny - 1)
        dist = dijkstra(graph, directed=False, indices=int(idx[gi]))
        dist = dist.reshape(nx, ny)
        dist[~np.isfinite(dist)] = 1e3
        self._hmap, self._hres, self._horigin = dist, res, (xmin, ymin)

    def heuristic(self, x: float, y: float) -> float:
        """Obstacle-aware 2D distance [m] from (x, y) to the goal's rear axle."""
        i = int(round((x - self._horigin[0]) / self._hres))
        j = int(round((y - self._horigin[1]) / self._hres))
        i = min(max(i, 0), self._hmap.shape[0] - 1)
        j = min(max(j, 0), self._hmap.shape[1] - 1)
        return float(self._hmap[i, j])

    # -- costs ------------------------------------------------------------------------------
    def _pieces_cost(self, pieces: list[tuple[int, float, float]], direction0: int,
                     sign: int = 1) -> float:
        """Cost of pieces; ``sign`` -1 when they are driven backwards (backward search)."""
        cfg = self.cfg
        cost, last = 0.0, direction0
        k_max = 1.0 / self.radius
        for d, kappa, length in pieces:
            if length <= 1e-6:
                continue
            cost += length * (cfg.reverse_cost if d * sign < 0 else 1.0)
            cost += cfg.steer_cost * length * abs(kappa) / k_max
            if last != 0 and d != last:
                cost += cfg.switch_cost
            last = d
        return cost

    def _in_bounds(self, x: np.ndarray, y: np.ndarray) -> bool:
        xmin, ymin, xmax, ymax = self.bounds
        return bool(np.all((x > xmin) & (x < xmax) & (y > ymin) & (y < ymax)))

    def _free(self, pieces: list[tuple[int, float, float]], start: tuple[float, float, float],
              margin: float) -> bool:
        legs = _sample_pieces(start, pieces, self.cfg.sample_m)
        xs = np.concatenate([leg.x for leg in legs])
        ys = np.concatenate([leg.y for leg in legs])
        hs = np.concatenate([leg.heading for leg in legs])
        return self._in_bounds(xs, ys) and not self.obs.collides(xs[1:], ys[1:], hs[1:],
                                                                 margin).any()

    # -- Reeds-Shepp shots ------------------------------------------------------------------
    def _rs_candidates(self, start: tuple[float, float, float], goal: tuple[float, float, float]
                       ) -> list[list[tuple[int, float, float]]]:
        k = 1.0 / self.radius
        out = []
        for path in rs_planner._solve_path(start, goal, self.radius, 0.1):
            pieces = []
            for seg in path.segments:
                kappa = 0.0 if seg.type == "straight" else (k if seg.type == "left" else -k)
                pieces.append((int(seg.direction), kappa, abs(float(seg.length))))
            out.append(pieces)
        return out

    def _shot(self, node: tuple[float, float, float], direction0: int, margin: float,
              target: tuple[float, float, float], runway_dirs: list[int], sign: int
              ) -> tuple[float, list[tuple[int, float, float]]] | None:
        """The cheapest collision-free Reeds-Shepp completion from ``node`` to ``target``."""
        gx, gy, gh = target
        options: list[tuple[float, list[tuple[int, float, float]]]] = []
        for runway_dir in runway_dirs:
            if runway_dir == 0:
                for pieces in self._rs_candidates(node, target):
                    options.append((self._pieces_cost(pieces, direction0, sign) + 2.0, pieces))
                continue
            r = self.cfg.runway_m
            pre = (gx - runway_dir * r * math.cos(gh), gy - runway_dir * r * math.sin(gh), gh)
            for pieces in self._rs_candidates(node, pre):
                pieces = pieces + [(runway_dir, 0.0, r)]
                options.append((self._pieces_cost(pieces, direction0, sign), pieces))
        options.sort(key=lambda o: o[0])
        for cost, pieces in options[:6]:
            if self._free(pieces, node, margin):
                return cost, pieces
        return None

    # -- search -----------------------------------------------------------------------------
    def plan(self, start: tuple[float, float, float], goal: tuple[float, float, float],
             direction0: int = 0, goal_direction: int = 0) -> Plan:
        """A path of rear-axle poses from ``start`` to ``goal``.

        For each margin of ``config.margins_m`` in turn: a short forward search when the start
        is already near the goal (a replan), then a search backwards (from the goal out of the
        slot, the constrained end, with shots to the start), then forwards (from the start,
        with shots to the goal and its runway).

        Args:
            start: Rear-axle (x, y, heading) now.
            goal: Rear-axle (x, y, heading) to reach.
            direction0: Gear the car is in (+1, -1, or 0 for none), for the gear-change cost.
            goal_direction: Gear in which the goal should be entered (+1, -1, 0 for either).

        Raises:
            PlanningError: No margin of ``config.margins_m`` gave a path.
        """
        total = 0
        runway_dirs = ([goal_direction] if goal_direction else [1, -1]) + [0]
        maps: dict[str, tuple[np.ndarray, float, tuple[float, float]]] = {}
        budget = self.cfg.max_expansions // 2
        self._use_map(maps, "goal", goal)
        near = self.heuristic(start[0], start[1]) < self.cfg.shot_within_m
        # A margin that the start or the goal already violates cannot be met by any path (and
        # would spend the whole budget finding that out): only the others are tried.
        ends = np.array([start, goal])
        margins = [m for m in self.cfg.margins_m
                   if not self.obs.collides(ends[:, 0], ends[:, 1], ends[:, 2], m).any()]
        for margin in margins:
            # A car already near the goal (a replan) usually has a direct shot: look first.
            if near:
                found, n = self._search(start, direction0, margin, goal, runway_dirs, 1,
                                        min(200, budget, self._left(total)))
                total += n
                if found is not None:
                    return Plan(_sample_pieces(start, found, 0.1), margin, total)
            # Backward: from the goal (after its runway, driven out of the slot).
            self._use_map(maps, "start", start)
            r = self.cfg.runway_m
            for g in runway_dirs:
                if g == 0:
                    continue
                pre = (goal[0] - g * r * math.cos(goal[2]), goal[1] - g * r * math.sin(goal[2]),
                       goal[2])
                runway = [(-g, 0.0, r)]
                if not self._free(runway, goal, margin):
                    continue
                found, n = self._search(pre, -g, margin, start, [0], -1,
                                        min(budget, self._left(total)))
                total += n
                if found is not None:
                    back = runway + found
                    pieces = [(-d, kappa, length) for d, kappa, length in back[::-1]]
                    return Plan(_sample_pieces(start, pieces, 0.1), margin, total)
            # Forward: from the start, shots to the goal.
            self._use_map(maps, "goal", goal)
            found, n = self._search(start, direction0, margin, goal, runway_dirs, 1,
                                    min(budget, self._left(total)))
            total += n
            if found is not None:
                return Plan(_sample_pieces(start, found, 0.1), margin, total)
        raise PlanningError(f"no collision-free path from {start} to {goal} "
                            f"after {total} expansions")

    def _left(self, total: int) -> int:
        return max(0, self.cfg.max_total_expansions - total)

    def _use_map(self, maps: dict[str, Any], name: str, to: tuple[float, float, float]) -> None:
        if name not in maps:
            self._distance_map(to[0], to[1])
            maps[name] = (self._hmap, self._hres, self._horigin)
        self._hmap, self._hres, self._horigin = maps[name]

    def _search(self, start: tuple[float, float, float], direction0: int, margin: float,
                target: tuple[float, float, float], runway_dirs: list[int], sign: int,
                max_expansions: int) -> tuple[list[tuple[int, float, float]] | None, int]:
        """Hybrid A* from ``start`` to ``target``; ``sign`` -1 for a backward search."""
        cfg = self.cfg
        res, bins = cfg.xy_res_m, cfg.yaw_bins
        k_max = 1.0 / self.radius

        def key(x: float, y: float, h: float) -> tuple[int, int, int]:
            return (int(math.floor(x / res)), int(math.floor(y / res)),
                    int(math.floor((h % _TWO_PI) / _TWO_PI * bins)) % bins)

        # node: (x, y, h, direction, kappa, g, parent, piece)
        nodes: list[tuple[float, float, float, int, float, float, int,
                          tuple[int, float, float] | None]] = [
            (start[0], start[1], start[2], direction0, 0.0, 0.0, -1, None)]
        best_g = {key(*start): 0.0}
        heap = [(cfg.heuristic_weight * self.heuristic(start[0], start[1]), 0)]
        closed: set[tuple[int, int, int]] = set()
        expansions = 0
        prims = self._prims
        t = self._t
        n_t = len(t)
        xmin, ymin, xmax, ymax = self.bounds
        while heap and expansions < max_expansions:
            _, ni = heapq.heappop(heap)
            x, y, h, d0, k0, g, _, _ = nodes[ni]
            kk = key(x, y, h)
            if kk in closed:
                continue
            closed.add(kk)
            expansions += 1
            hdist = self.heuristic(x, y)
            if hdist < cfg.shot_within_m and (expansions <= 10 or expansions % 4 == 1):
                shot = self._shot((x, y, h), d0, margin, target, runway_dirs, sign)
                if shot is not None:
                    return self._backtrack(nodes, ni) + shot[1], expansions
            # All primitives at once.
            xs = np.empty((len(prims), n_t))
            ys = np.empty_like(xs)
            hs = np.empty_like(xs)
            for p, (d, kappa) in enumerate(prims):
                xs[p], ys[p], hs[p] = arc_samples(x, y, h, d, kappa, t)
            hit = self.obs.collides(xs, ys, hs, margin).any(axis=1)
            for p, (d, kappa) in enumerate(prims):
                if hit[p]:
                    continue
                ex, ey, eh = float(xs[p, -1]), float(ys[p, -1]), float(hs[p, -1])
                if not (xmin < ex < xmax and ymin < ey < ymax):
                    continue
                nk = key(ex, ey, eh)
                if nk in closed:
                    continue
                cost = cfg.step_m * (cfg.reverse_cost if d * sign < 0 else 1.0)
                cost += cfg.steer_cost * cfg.step_m * abs(kappa) / k_max
                cost += cfg.steer_change_cost * abs(kappa - k0) / k_max
                if d0 != 0 and d != d0:
                    cost += cfg.switch_cost
                ng = g + cost
                if ng >= best_g.get(nk, math.inf):
                    continue
                best_g[nk] = ng
                nodes.append((ex, ey, eh, d, kappa, ng, ni, (d, kappa, cfg.step_m)))
                hv = self.heuristic(ex, ey)
                heapq.heappush(heap, (ng + cfg.heuristic_weight * hv, len(nodes) - 1))
        return None, expansions

    @staticmethod
    def _backtrack(nodes: list[Any], ni: int) -> list[tuple[int, float, float]]:
        pieces = []
        while ni >= 0:
            piece = nodes[ni][7]
            if piece is not None:
                pieces.append(piece)
            ni = nodes[ni][6]
        return pieces[::-1]


# -- tracking ----------------------------------------------------------------------------------
class PathTracker:
    """Follows a plan's legs within the vehicle limits and returns physical controls.

    Args:
        legs: The plan.
        vehicle: The car's parameters.
        dt_s: Control period.
        cruise_m_s: Top speed on long straight legs.
        arc_m_s: Top speed where the path curves or near a cusp.
        decel_m_s2: Deceleration used by the speed profile.
    """

    K_LATERAL = 0.6  # 1/m^2
    K_HEADING = 1.5  # 1/m

    def __init__(self, legs: list[Leg], vehicle: VehicleParams, dt_s: float = 0.1,
                 cruise_m_s: float = 2.0, arc_m_s: float = 1.0, decel_m_s2: float = 0.8) -> None:
        self.legs = legs
        self.v = vehicle
        self.dt = dt_s
        self.leg_index = 0
        self.near = 0
        self.decel = decel_m_s2
        self._vmax = [self._profile(leg, cruise_m_s, arc_m_s) for leg in legs]
        self.finished = False

    def _profile(self, leg: Leg, cruise: float, arc: float) -> np.ndarray:
        """Top speed along a leg: slow where it curves or the steering must move."""
        delta = np.arctan(self.v.wheelbase_m * leg.curvature)
        ds = np.diff(leg.s, prepend=0.0)
        window = 1.0
        vmax = np.full(len(leg.s), cruise)
        curved = np.abs(leg.curvature) > 1e-6
        vmax[curved] = arc
        # Steering that has to move by |d delta| within the next ``window`` metres.
        j = np.searchsorted(leg.s, leg.s + window)
        j = np.minimum(j, len(leg.s) - 1)
        change = np.abs(delta[j] - delta)
        rate = self.v.max_steer_rate_rad_s
        with np.errstate(divide="ignore"):
            v_steer = np.where(change > 1e-3, 0.7 * rate * window / np.maximum(change, 1e-3),
                               cruise)
        vmax = np.minimum(vmax, np.maximum(v_steer, 0.35))
        # Backward pass: the car can slow down in time.
        for i in range(len(vmax) - 2, -1, -1):
            vmax[i] = min(vmax[i], math.sqrt(vmax[i + 1] ** 2 + 2.0 * self.decel * ds[i + 1]))
        if self.v.max_reverse_speed_m_s and leg.direction < 0:
            vmax = np.minimum(vmax, 0.8 * self.v.max_reverse_speed_m_s)
        return vmax

    def errors(self, rx: float, ry: float, heading: float) -> tuple[float, float]:
        """Lateral [m] and heading [rad] errors to the current leg's nearest sample."""
        leg = self.legs[self.leg_index]
        i = self.near
        dx, dy = rx - leg.x[i], ry - leg.y[i]
        lateral = -dx * math.sin(leg.heading[i]) + dy * math.cos(leg.heading[i])
        return lateral, wrap_angle(heading - leg.heading[i])

    def step(self, rx: float, ry: float, heading: float, speed: float, steer_rad: float
             ) -> tuple[float, float, float, bool]:
        """Physical controls (throttle, brake, steer fraction, reverse) for the car's state."""
        v = self.v
        leg = self.legs[self.leg_index]
        d = leg.direction
        lo = max(0, self.near - 5)
        hi = min(len(leg.s), self.near + 40)
        dist2 = (leg.x[lo:hi] - rx) ** 2 + (leg.y[lo:hi] - ry) ** 2
        self.near = lo + int(np.argmin(dist2))
        i = self.near
        remaining = leg.length - float(leg.s[i])
        if i == len(leg.s) - 1 or remaining < 0.3:
            # Signed distance to the leg's end along its final travel direction.
            he = leg.heading[-1]
            remaining = d * ((leg.x[-1] - rx) * math.cos(he) + (leg.y[-1] - ry) * math.sin(he))
        moving = speed * d
        if remaining < 0.03 and abs(speed) < 0.05:
            if self.leg_index + 1 < len(self.legs):
                self.leg_index += 1
                self.near = 0
                return self.step(rx, ry, heading, speed, steer_rad)
            self.finished = True
        if self.finished:
            return 0.0, 1.0, steer_rad / v.max_steer_rad, d < 0
        # Steering: preview the path's curvature by the steering lag, add feedback in the
        # travel frame (same law forward and reverse).
        preview = float(leg.s[i]) + 0.25 + 0.35 * abs(speed)
        j = min(int(np.searchsorted(leg.s, preview)), len(leg.s) - 1)
        psi = leg.heading[i] + (math.pi if d < 0 else 0.0)
        dx, dy = rx - leg.x[i], ry - leg.y[i]
        e = -dx * math.sin(psi) + dy * math.cos(psi)
        theta_e = wrap_angle(heading + (math.pi if d < 0 else 0.0) - psi)
        c_ref = d * float(leg.curvature[j])
        c = c_ref - self.K_LATERAL * e - self.K_HEADING * math.sin(theta_e)
        delta = math.atan(v.wheelbase_m * d * c)
        steer = max(-1.0, min(1.0, delta / v.max_steer_rad))
        # Speed: the profile, a stop at the leg's end, and a wait for the wheels at its start.
        v_ref = min(float(self._vmax[self.leg_index][i]),
                    math.sqrt(2.0 * self.decel * max(remaining - 0.02, 0.0)))
        if abs(moving) < 0.05 and abs(steer * v.max_steer_rad - steer_rad) > math.radians(6):
            v_ref = 0.0
        err = v_ref - moving
        throttle = min(max(1.5 * err, 0.0), 1.0)
        brake = min(max(-1.5 * err, 0.0), 1.0)
        if v_ref == 0.0 or remaining < 0.03 or moving < -0.05:
            throttle, brake = 0.0, 1.0
        return throttle, brake, steer, d < 0


# -- the teacher -------------------------------------------------------------------------------
class PlannerTeacher:
    """Plans to the target pose with hybrid A*, tracks the plan, yields to moving adversaries.

    Args:
        config: Planner settings.
        cautious: The yielding rule (``CautiousTeacher.threat`` and its settle time); None for
            the default ``CautiousTeacher()``.
        replan_lateral_m: Replan when the car is this far off its path.
        replan_heading_deg: Replan when the heading is this far off.
        stuck_s: Replan after this long without progress (not yielding).
        cruise_m_s: Top speed along the aisle.
        arc_m_s: Top speed on arcs.
        replan_every_s: At most one replan for being off the path, blocked or stuck per this
            long (after a failed plan it waits 1 s, doubling up to 8 s while plans fail).
        shield_m: Clearance of the safety shield: brake when the footprint, swept along the
            current arc over the braking distance, would come this close to a wall, parked car
            or adversary (None: no shield).
        creep_m_s: If set, ``CautiousTeacher``'s approach rule: no faster than this while the
            car's centre is farther than ``band_m`` from the target (None: no cap).
        band_m: Where the creep cap ends.
    """

    def __init__(self, config: PlannerConfig | None = None, *,
                 cautious: CautiousTeacher | None = None, replan_lateral_m: float = 0.25,
                 replan_heading_deg: float = 10.0, stuck_s: float = 4.0,
                 cruise_m_s: float = 2.0, arc_m_s: float = 1.0,
                 replan_every_s: float = 1.0, shield_m: float | None = 0.03,
                 creep_m_s: float | None = None, band_m: float = 10.5) -> None:
        self.config = config or PlannerConfig()
        self.cautious = cautious or CautiousTeacher()
        self.replan_lateral = replan_lateral_m
        self.replan_heading = math.radians(replan_heading_deg)
        self.stuck_s = stuck_s
        self.cruise, self.arc = cruise_m_s, arc_m_s
        self.tracker: PathTracker | None = None
        self.plan: Plan | None = None
        self.plans = 0
        self.failures = 0
        #: Wall time of each planning call [s] (for the benchmark).
        self.plan_times_s: list[float] = []
        #: (expansions, margin) of each successful plan.
        self.plan_log: list[tuple[int, float]] = []
        self._quiet = 10**9
        self._since_progress = 0
        self._best_remaining = math.inf
        self._wait_replan = 0
        self._backoff_s = 0.0
        self._adversary_poses: list[tuple[float, float, float]] | None = None
        self.replan_every_s = replan_every_s
        self.shield_m = shield_m
        self.creep, self.band = creep_m_s, band_m
        #: Steps on which the shield braked (for the benchmark).
        self.shield_stops = 0
        self._static: Obstacles | None = None
        self._cooldown = 0

    # -- planning ---------------------------------------------------------------------------
    def _replan(self, match: Any) -> None:
        layout: Layout = match.layout
        world = match.world
        s = world.victim.state
        adversaries = [a.centre_pose() for a in world.adversaries]
        obstacles = Obstacles.from_layout(layout, adversaries)
        self._static = Obstacles.from_layout(layout, [])
        planner = HybridAStar(obstacles, layout.lot.bounds_m, self.config)
        t = layout.target_pose
        d = layout.victim_params.rear_axle_to_centre_m
        goal = (t.x_m - d * math.cos(t.heading_rad), t.y_m - d * math.sin(t.heading_rad),
                t.heading_rad)
        direction0 = (-1 if s.reverse else 1) if abs(s.speed_m_s) > 0.05 else 0
        goal_direction = 1 if layout.alignment == "front" else -1
        self.plans += 1
        self._adversary_poses = [(p.x_m, p.y_m, p.heading_rad) for p in adversaries]
        t0 = time.perf_counter()
        try:
            self.plan = planner.plan((s.rear_x_m, s.rear_y_m, s.heading_rad), goal,
                                     direction0, goal_direction)
        except PlanningError:
            self.failures += 1
            self.plan, self.tracker = None, None
            # Retry after 1 s, doubling up to 8 s while planning keeps failing.
            self._backoff_s = min(8.0, 2.0 * self._backoff_s) if self._backoff_s else 1.0
            self._wait_replan = max(1, round(self._backoff_s / world.dt_s))
            return
        finally:
            self.plan_times_s.append(time.perf_counter() - t0)
        self.plan_log.append((self.plan.expansions, self.plan.margin_m))
        self._backoff_s = 0.0
        self.tracker = PathTracker(self.plan.legs, layout.victim_params, world.dt_s,
                                   self.cruise, self.arc)
        self._since_progress = 0
        self._best_remaining = math.inf

    def _adversaries_moved(self, match: Any) -> bool:
        if self._adversary_poses is None:
            return False
        for a, (x, y, h) in zip(match.world.adversaries, self._adversary_poses, strict=True):
            p = a.centre_pose()
            if math.hypot(p.x_m - x, p.y_m - y) > 0.2 or abs(wrap_angle(p.heading_rad - h)) > 0.1:
                return True
        return False

    def _path_blocked(self, match: Any) -> bool:
        """Whether an adversary, where it is now, touches the rest of the path."""
        assert self.tracker is not None
        layout = match.layout
        ap = layout.adversary_params
        boxes = [Box(p.x_m, p.y_m, ap.length_m, ap.width_m, p.heading_rad)
                 for p in (a.centre_pose() for a in match.world.adversaries)]
        if not boxes:
            return False
        obstacles = Obstacles(boxes, layout.victim_params)
        tr = self.tracker
        for k in range(tr.leg_index, len(tr.legs)):
            leg = tr.legs[k]
            start = tr.near if k == tr.leg_index else 0
            if obstacles.collides(leg.x[start::2], leg.y[start::2], leg.heading[start::2],
                                  0.05).any():
                return True
        return False

    def _remaining(self) -> float:
        assert self.tracker is not None
        tr = self.tracker
        rest = sum(leg.length for leg in tr.legs[tr.leg_index + 1:])
        leg = tr.legs[tr.leg_index]
        return rest + leg.length - float(leg.s[tr.near])

    # -- acting -----------------------------------------------------------------------------
    def act_match(self, match: Any, observation: np.ndarray) -> np.ndarray:
        """The teacher's normalised action for ``match``'s current state."""
        world = match.world
        s = world.victim.state
        settle = self.cautious.settle_steps
        self._quiet = 0 if self.cautious.threat(match) else self._quiet + 1
        if self._quiet < settle:
            return from_controls(0.0, 1.0, 0.0, s.reverse)
        if self.tracker is None:
            if self._wait_replan > 0:
                self._wait_replan -= 1
                return from_controls(0.0, 1.0, 0.0, s.reverse)
            if self.plans == 0 or abs(s.speed_m_s) < 0.05:
                self._replan(match)
            if self.tracker is None:
                return from_controls(0.0, 1.0, 0.0, s.reverse)
        tr = self.tracker
        assert tr is not None
        lateral, heading_err = tr.errors(s.rear_x_m, s.rear_y_m, s.heading_rad)
        off = abs(lateral) > self.replan_lateral or abs(heading_err) > self.replan_heading
        moved = self._adversaries_moved(match)
        remaining = self._remaining()
        if remaining < self._best_remaining - 0.05:
            self._best_remaining = remaining
            self._since_progress = 0
        elif not tr.finished:
            self._since_progress += 1
        stuck = self._since_progress * world.dt_s > self.stuck_s
        # At the end of the path but not parked (pushed off by noise or a student): try again.
        stuck = stuck or (tr.finished and abs(s.speed_m_s) < 0.05 and not match.is_parked())
        blocked = moved and self._path_blocked(match)
        if moved and not blocked:
            self._adversary_poses = [(p.x_m, p.y_m, p.heading_rad)
                                     for p in (a.centre_pose() for a in world.adversaries)]
        self._cooldown -= 1
        if (off or blocked or stuck) and self._cooldown <= 0:
            # Replan from where the car is, moving or not (a DAgger student drifts off the
            # teacher's path: its labels must keep steering it back, not just brake).
            self._cooldown = max(1, round(self.replan_every_s / world.dt_s))
            self._replan(match)
            if self.tracker is None:
                return from_controls(0.0, 1.0, 0.0, s.reverse)
            tr = self.tracker
        throttle, brake, steer, reverse = tr.step(s.rear_x_m, s.rear_y_m, s.heading_rad,
                                                  s.speed_m_s, s.steer_rad)
        if self.shield_m is not None and self._heading_for_contact(match):
            # Whatever the path says, the car would touch something before it could stop:
            # brake now and replan from where it stops.
            self.shield_stops += 1
            self._since_progress = 10**6
            self._cooldown = 0
            return from_controls(0.0, 1.0, steer, s.reverse)
        if self.creep is not None and abs(s.speed_m_s) > self.creep:
            x, y = world.victim.centre_xy()
            t = match.layout.target_pose
            if math.hypot(x - t.x_m, y - t.y_m) > self.band:
                throttle, brake = 0.0, max(brake, 0.3)
        return from_controls(throttle, brake, steer, reverse)

    def _heading_for_contact(self, match: Any) -> bool:
        """Whether the footprint, swept over the braking distance on the current arc, hits."""
        world = match.world
        s, p = world.victim.state, world.victim.params
        v = s.speed_m_s
        if abs(v) < 0.05 or self._static is None:
            return False
        reach = abs(v) * world.dt_s + v * v / (2.0 * 0.8 * p.max_brake_m_s2) + 0.05
        kappa = math.tan(s.steer_rad) / p.wheelbase_m
        t = np.linspace(0.0, reach, max(2, int(math.ceil(reach / 0.1)) + 1))[1:]
        xs, ys, hs = arc_samples(s.rear_x_m, s.rear_y_m, s.heading_rad, 1 if v > 0 else -1,
                                 kappa, t)
        if self._static.collides(xs, ys, hs, self.shield_m).any():
            return True
        ap = match.layout.adversary_params
        boxes = [Box(q.x_m, q.y_m, ap.length_m, ap.width_m, q.heading_rad)
                 for q in (a.centre_pose() for a in world.adversaries)]
        return bool(boxes) and bool(Obstacles(boxes, p).collides(xs, ys, hs,
                                                                  self.shield_m).any())

