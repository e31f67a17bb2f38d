"""Plane geometry on layout boxes: footprints, containment, overlap, angle helpers."""

from __future__ import annotations

import math

from advtest.scenario.layout import Box, Pose, VehicleParams


def normalize_angle(angle_rad: float) -> float:
    """The same angle in (-pi, pi]."""
    while angle_rad > math.pi:
        angle_rad -= 2.0 * math.pi
    while angle_rad <= -math.pi:
        angle_rad += 2.0 * math.pi
    return angle_rad


def flip_heading(heading_rad: float) -> float:
    """The opposite heading in (-pi, pi]; exact for +-pi/2 (the slot headings)."""
    heading_rad = normalize_angle(heading_rad)
    return heading_rad - math.pi if heading_rad > 0 else heading_rad + math.pi


def footprint(pose: Pose, params: VehicleParams) -> Box:
    """The rectangle a vehicle of ``params`` covers at ``pose`` (pose = geometric centre)."""
    return Box(pose.x_m, pose.y_m, params.length_m, params.width_m, pose.heading_rad)


def box_inside(inner: Box, outer: Box, tolerance_m: float = 1e-9) -> bool:
    """Whether every corner of ``inner`` lies in ``outer`` (within ``tolerance_m``)."""
    grown = Box(
        outer.x_m,
        outer.y_m,
        outer.length_m + 2 * tolerance_m,
        outer.width_m + 2 * tolerance_m,
        outer.heading_rad,
    )
    return all(grown.contains(x, y) for x, y in inner.corners())


def boxes_overlap(a: Box, b: Box) -> bool:
    """Whether two boxes share interior area (separating axis test; touching is no overlap)."""
    corners_a, corners_b = a.corners(), b.corners()
    for box in (a, b):
        for axis_angle in (box.heading_rad, box.heading_rad + math.pi / 2):
            ax, ay = math.cos(axis_angle), math.sin(axis_angle)
            proj_a = [x * ax + y * ay for x, y in corners_a]
            proj_b = [x * ax + y * ay for x, y in corners_b]
            if max(proj_a) <= min(proj_b) + 1e-9 or max(proj_b) <= min(proj_a) + 1e-9:
                return False
    return True


def max_abs_trig_extent(sin_coeff: float, cos_coeff: float, lo_rad: float, hi_rad: float) -> float:
    """Max of ``sin_coeff*|sin h| + cos_coeff*|cos h|`` over ``h`` in ``[lo_rad, hi_rad]``.

    With ``sin_coeff = length/2`` and ``cos_coeff = width/2`` this is the half extent across x
    of a box whose heading ranges over the interval. Exact: the kinks at multiples of pi/2 are
    minima, so the maximum is at an end or at a stationary point ``+-atan2(a, b) + k*pi``.
    """
    candidates = [lo_rad, hi_rad]
    theta = math.atan2(sin_coeff, cos_coeff)
    k_lo = math.floor((lo_rad - math.pi) / math.pi)
    k_hi = math.ceil((hi_rad + math.pi) / math.pi)
    for k in range(k_lo, k_hi + 1):
        for t in (theta + k * math.pi, -theta + k * math.pi):
            if lo_rad <= t <= hi_rad:
                candidates.append(t)
    return max(sin_coeff * abs(math.sin(h)) + cos_coeff * abs(math.cos(h)) for h in candidates)
