"""Top-down RGB frames of a match: the envs' ``render_mode="rgb_array"``.

One frame is the lot seen from above, north up, at ``PIXELS_PER_M``: the walls, the slots'
lines, the parked cars, the target slot, the victim and the adversaries as filled rectangles
(their footprints), each car with a light stripe across its front so that its heading shows.
It is drawn with numpy (a point-in-box test over each rectangle's pixel window), a few
milliseconds a frame, so that gymnasium's and SB3's video wrappers (``RecordVideo``,
``VecVideoRecorder``) can record episodes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from advtest.scenario.layout import Box

#: Resolution of a frame [pixels per metre].
PIXELS_PER_M = 12.0
#: gymnasium's ``render_fps``: the shipped scenarios' control rate (a scenario's
#: ``episode.control_hz`` can differ; a frame is always one control step).
RENDER_FPS = 10
#: The only render mode (each env's metadata holds its own list of it).
RENDER_MODES = ("rgb_array",)

ASPHALT = (62, 64, 70)
WALL = (20, 20, 22)
PARKED = (128, 134, 146)
TARGET = (64, 140, 76)
VICTIM = (52, 120, 230)
ADVERSARY = (220, 60, 50)
FRONT = (245, 245, 245)
LINE = (150, 150, 150)
#: Width of a slot's painted line [m].
LINE_M = 0.15


def checked_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` if advtest's envs can render it (None or ``rgb_array``), else ValueError."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be None or one of {list(RENDER_MODES)}, got "
                         f"{render_mode!r}")
    return render_mode


def _fill(image: np.ndarray, box: Box, colour: tuple[int, int, int], origin: tuple[float, float],
          scale: float) -> None:
    """Paint the pixels whose centres lie in ``box`` (image row 0 is the lot's north edge)."""
    xmin, ymax = origin
    height, width = image.shape[:2]
    corners = box.corners()
    xs = [x for x, _ in corners]
    ys = [y for _, y in corners]
    c0 = max(0, int(math.floor((min(xs) - xmin) * scale)))
    c1 = min(width, int(math.ceil((max(xs) - xmin) * scale)) + 1)
    r0 = max(0, int(math.floor((ymax - max(ys)) * scale)))
    r1 = min(height, int(math.ceil((ymax - min(ys)) * scale)) + 1)
    if c0 >= c1 or r0 >= r1:
        return
    px = xmin + (np.arange(c0, c1) + 0.5) / scale - box.x_m  # pixel centres, box-relative
    py = ymax - (np.arange(r0, r1) + 0.5) / scale - box.y_m
    c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
    along = c * px[None, :] + s * py[:, None]
    across = -s * px[None, :] + c * py[:, None]
    inside = (np.abs(along) <= box.length_m / 2.0) & (np.abs(across) <= box.width_m / 2.0)
    image[r0:r1, c0:c1][inside] = colour


def _car_boxes(vehicle: Any) -> tuple[Box, Box]:
    """A car's footprint and the stripe across its front (a fifth of its length)."""
    x, y = vehicle.centre_xy()
    h, p = vehicle.state.heading_rad, vehicle.params
    stripe = p.length_m / 5.0
    ahead = (p.length_m - stripe) / 2.0
    return (Box(x, y, p.length_m, p.width_m, h),
            Box(x + ahead * math.cos(h), y + ahead * math.sin(h), stripe, p.width_m, h))


def frame_extent(layout: Any) -> tuple[float, float, float, float]:
    """``(xmin, ymin, xmax, ymax)`` [m] that a frame shows: the lot's bounds and its walls."""
    xmin, ymin, xmax, ymax = layout.lot.bounds_m
    for wall in layout.lot.walls:  # the walls lie just outside the bounds
        corners = wall.corners()
        xmin, xmax = min(xmin, *(x for x, _ in corners)), max(xmax, *(x for x, _ in corners))
        ymin, ymax = min(ymin, *(y for _, y in corners)), max(ymax, *(y for _, y in corners))
    return xmin, ymin, xmax, ymax


def draw_match(match: Any, pixels_per_m: float = PIXELS_PER_M) -> np.ndarray:
    """The match now, as an ``(H, W, 3)`` uint8 image of ``frame_extent`` (north up).

    The pixel of row ``r`` and column ``c`` shows the point
    ``(xmin + (c + 0.5) / pixels_per_m, ymax - (r + 0.5) / pixels_per_m)``.
    """
    layout = match.layout
    xmin, ymin, xmax, ymax = frame_extent(layout)
    width = max(1, int(math.ceil((xmax - xmin) * pixels_per_m)))
    height = max(1, int(math.ceil((ymax - ymin) * pixels_per_m)))
    image = np.empty((height, width, 3), dtype=np.uint8)
    image[:] = ASPHALT
    origin = (xmin, ymax)
    for slot in layout.lot.slots:  # painted lines: the slot, less a line's width inside
        outline = slot.box()
        _fill(image, outline, LINE, origin, pixels_per_m)
        _fill(image, Box(outline.x_m, outline.y_m, outline.length_m - 2 * LINE_M,
                         outline.width_m - 2 * LINE_M, outline.heading_rad), ASPHALT, origin,
              pixels_per_m)
    _fill(image, layout.target_slot.box(), TARGET, origin, pixels_per_m)
    params = layout.victim_params
    for pose in layout.parked:
        _fill(image, Box(pose.x_m, pose.y_m, params.length_m, params.width_m, pose.heading_rad),
              PARKED, origin, pixels_per_m)
    for wall in layout.lot.walls:
        _fill(image, wall, WALL, origin, pixels_per_m)
    cars = [(match.world.victim, VICTIM)] + [(a, ADVERSARY) for a in match.world.adversaries]
    for vehicle, colour in cars:
        body, front = _car_boxes(vehicle)
        _fill(image, body, colour, origin, pixels_per_m)
        _fill(image, front, FRONT, origin, pixels_per_m)
    return image
