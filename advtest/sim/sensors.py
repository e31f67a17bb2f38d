"""Range sensor: rays from the victim's centre against every box in the scene, in numpy.

Ray casting against a handful of oriented rectangles is done with the slab method, vectorised over
rays and boxes at once; it measured faster than pymunk's segment queries for this scene size
(see benchmarks/). The boxes are the same rectangles as the pymunk shapes.
"""

from __future__ import annotations

import math

import numpy as np


class RangeSensor:
    """``n_rays`` evenly spaced rays over 360 degrees, clipped at ``max_range_m``.

    Args:
        n_rays: Number of rays; ray 0 points along the car's heading, then counter-clockwise.
        max_range_m: Reading when nothing is hit.
    """

    def __init__(self, n_rays: int = 16, max_range_m: float = 10.0) -> None:
        self.n_rays = n_rays
        self.max_range_m = max_range_m
        self._angles = np.arange(n_rays) * (2.0 * math.pi / n_rays)

    def read(
        self,
        x_m: float,
        y_m: float,
        heading_rad: float,
        box_centres: np.ndarray,
        box_half_sizes: np.ndarray,
        box_cos_sin: np.ndarray,
    ) -> np.ndarray:
        """Distances along each ray to the nearest box, ``max_range_m`` if none.

        Args:
            x_m: Ray origin x.
            y_m: Ray origin y.
            heading_rad: Heading that ray 0 points along.
            box_centres: (B, 2) box centres.
            box_half_sizes: (B, 2) half length (along box heading) and half width.
            box_cos_sin: (B, 2) cos and sin of each box's heading.

        Returns:
            (n_rays,) float32 distances.
        """
        angles = self._angles + heading_rad
        dirs = np.stack((np.cos(angles), np.sin(angles)), axis=1)  # (R, 2)
        if len(box_centres) == 0:
            return np.full(self.n_rays, self.max_range_m, dtype=np.float32)
        c, s = box_cos_sin[:, 0:1], box_cos_sin[:, 1:2]  # (B, 1)
        ox, oy = x_m - box_centres[:, 0:1], y_m - box_centres[:, 1:2]
        # Origin and directions in each box's frame: (B, 1) and (B, R).
        o_u, o_v = c * ox + s * oy, -s * ox + c * oy
        d_u = c * dirs[:, 0] + s * dirs[:, 1]
        d_v = -s * dirs[:, 0] + c * dirs[:, 1]
        hu, hv = box_half_sizes[:, 0:1], box_half_sizes[:, 1:2]
        # A direction component of (nearly) zero: the slab is "always" crossed when the origin
        # lies inside it and never otherwise, instead of 0 * inf = NaN.
        tiny = 1e-12
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            safe_u = np.where(np.abs(d_u) < tiny, tiny, d_u)
            safe_v = np.where(np.abs(d_v) < tiny, tiny, d_v)
            inv_u, inv_v = 1.0 / safe_u, 1.0 / safe_v
            t1u, t2u = (-hu - o_u) * inv_u, (hu - o_u) * inv_u
            t1v, t2v = (-hv - o_v) * inv_v, (hv - o_v) * inv_v
            inside_u, inside_v = np.abs(o_u) <= hu, np.abs(o_v) <= hv
            flat_u, flat_v = np.abs(d_u) < tiny, np.abs(d_v) < tiny
            t1u = np.where(flat_u, np.where(inside_u, -np.inf, np.inf), t1u)
            t2u = np.where(flat_u, np.where(inside_u, np.inf, np.inf), t2u)
            t1v = np.where(flat_v, np.where(inside_v, -np.inf, np.inf), t1v)
            t2v = np.where(flat_v, np.where(inside_v, np.inf, np.inf), t2v)
        t_near = np.maximum(np.minimum(t1u, t2u), np.minimum(t1v, t2v))
        t_far = np.minimum(np.maximum(t1u, t2u), np.maximum(t1v, t2v))
        # Inside a box (t_near < 0 < t_far) reads 0: the car overlaps something.
        hit = (t_far >= np.maximum(t_near, 0.0)) & (t_near < np.inf)
        dist = np.where(hit, np.maximum(t_near, 0.0), np.inf).min(axis=0)
        return np.minimum(dist, self.max_range_m).astype(np.float32)
