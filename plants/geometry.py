"""Planar geometry of a berth: the quay as a keep-out region and the hull's points.

Shared by the berthing controller (:mod:`controllers.nmpc`, where the clearance
enters the optimal control problem as a smooth CasADi expression) and the berthing
metrics (:mod:`workbench.sim.metrics.berthing`, the exact clearance of the hull
outline along a run). Earth frame x north, y east, psi clockwise from north; body
frame x forward, y starboard; m and rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.errors import InputError

__all__ = ["Quay", "hull_outline", "hull_points", "quay_clearance"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Quay:
    """A quay as a keep-out region in the earth frame.

    Parameters
    ----------
    vertices : array_like, shape (m, 2)
        (x north, y east) in m. Two points: the quay face as an infinite line,
        the keep-out being the half-plane on the side away from ``water_point``.
        Three or more: a convex polygon (the quay body) to stay out of.
    margin : float
        Safety margin every hull point keeps from the region, m.
    water_point : array_like, shape (2,)
        Any point on the water side (needed for a line; for a polygon it is unused).
    smoothing : float
        Sharpness of the smooth maximum over the polygon edges, 1/m (polygon only).
        The constraint is made conservative by ``log(m) / smoothing``.
    """

    vertices: Array
    margin: float = 0.0
    water_point: Array | None = None
    smoothing: float = 40.0

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 2:
            raise InputError(
                f"quay vertices must have shape (m >= 2, 2) in m; got shape {v.shape}"
            )
        if not np.isfinite(v).all():
            raise InputError(f"quay vertices must be finite; got {v.tolist()}")
        if not (math.isfinite(self.margin) and self.margin >= 0.0):
            raise InputError(f"quay margin = {self.margin!r} m; expected a finite value >= 0")
        object.__setattr__(self, "vertices", v)
        if v.shape[0] == 2:
            if self.water_point is None:
                raise InputError("quay given as a line needs water_point (a point on the water)")
            wp = np.asarray(self.water_point, dtype=float)
            if wp.shape != (2,):
                raise InputError(f"water_point must have shape (2,); got {wp.shape}")
            object.__setattr__(self, "water_point", wp)
            if abs(self._line_distance(wp[0], wp[1], side=1.0)) < 1e-9:
                raise InputError(f"water_point {wp.tolist()} lies on the quay line")
        else:
            # orient counter-clockwise in (x, y) so outward normals are consistent
            area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
            if abs(area) < 1e-12:
                raise InputError("quay polygon has zero area")
            if area < 0:
                object.__setattr__(self, "vertices", v[::-1].copy())

    @property
    def is_line(self) -> bool:
        """Whether the quay is a line (half-plane) rather than a polygon."""
        return self.vertices.shape[0] == 2

    def _line_distance(self, px: Any, py: Any, side: float | None = None) -> Any:
        p0, p1 = self.vertices
        d = p1 - p0
        nrm = float(np.hypot(*d))
        cross = (d[0] * (py - p0[1]) - d[1] * (px - p0[0])) / nrm
        if side is None:
            wp = self.water_point
            assert wp is not None
            side = float(np.sign(self._line_distance(wp[0], wp[1], side=1.0)))
        return side * cross

    def _edge_distances(self, px: Any, py: Any) -> list[Any]:
        v = self.vertices
        out = []
        for i in range(v.shape[0]):
            a, b = v[i], v[(i + 1) % v.shape[0]]
            e = b - a
            nrm = float(np.hypot(*e))
            # counter-clockwise polygon in (x, y): outward normal is (e_y, -e_x)
            out.append((e[1] * (px - a[0]) - e[0] * (py - a[1])) / nrm)
        return out

    def clearance_symbolic(self, px: Any, py: Any) -> Any:
        """Smooth, conservative clearance of a point (CasADi), m (>= 0 outside)."""
        if self.is_line:
            return self._line_distance(px, py)
        d = self._edge_distances(px, py)
        k = self.smoothing
        m = len(d)
        return ca.log(sum(ca.exp(k * di) for di in d)) / k - math.log(m) / k

    def clearance(self, points: ArrayLike) -> Array:
        """Exact clearance of points, m: distance outside the region, negative inside.

        Parameters
        ----------
        points : array_like, shape (n, 2)
            (x, y) earth-frame points, m.
        """
        p = np.atleast_2d(np.asarray(points, dtype=float))
        if self.is_line:
            return np.asarray(self._line_distance(p[:, 0], p[:, 1]), dtype=float)
        d = np.array(self._edge_distances(p[:, 0], p[:, 1]))  # (m, n)
        inside = np.max(d, axis=0)
        # outside: Euclidean distance to the polygon boundary
        v = self.vertices
        dist = np.full(p.shape[0], np.inf)
        for i in range(v.shape[0]):
            a, b = v[i], v[(i + 1) % v.shape[0]]
            e = b - a
            s = np.clip(((p - a) @ e) / (e @ e), 0.0, 1.0)
            dist = np.minimum(dist, np.hypot(*(p - (a + s[:, None] * e)).T))
        return np.where(inside < 0.0, inside, dist)


def hull_outline(length: float, beam: float) -> Array:
    """Hull outline in body axes (x forward, y starboard), m, shape (6, 2): the default
    :meth:`plants.core.Plant.outline`, and the shape drawn and scored for a ship known
    only by its length and beam.

    Bow point at ``L/2``, shoulders at ``0.35 L``, square stern.
    """
    xs = np.array([0.5, 0.35, -0.5, -0.5, 0.35, 0.5]) * float(length)
    ys = np.array([0.0, 0.5, 0.5, -0.5, -0.5, 0.0]) * float(beam)
    return np.column_stack([xs, ys])


def hull_points(length: float, beam: float) -> Array:
    """Body-frame points that bound the hull for the keep-out constraint, m, shape (6, 2).

    Bow, the four shoulders of a box of ``0.8 length`` by ``beam`` and the stern
    centre; a convex hull of an ordinary waterplane lies inside their convex hull
    to within the bow taper.
    """
    L, B = float(length), float(beam)
    return np.array(
        [
            [0.5 * L, 0.0],
            [0.35 * L, 0.5 * B],
            [0.35 * L, -0.5 * B],
            [-0.5 * L, 0.5 * B],
            [-0.5 * L, -0.5 * B],
            [-0.5 * L, 0.0],
        ]
    )


def quay_clearance(quay: Quay, outline: ArrayLike, x: float, y: float, psi: float) -> float:
    """Minimum clearance of a hull outline at pose (x, y, psi) from the quay, m.

    Parameters
    ----------
    quay : Quay
    outline : array_like, shape (n, 2)
        Hull polygon in body coordinates (x forward, y starboard), m.
    x, y, psi : float
        Pose of the body origin, m, m, rad.

    Returns
    -------
    float
        Smallest distance of the outline vertices to the keep-out region, m
        (negative: the hull is inside, i.e. contact). For a line quay this is
        exact for any polygon outline; for a polygon quay it is the vertex
        distance (the hull sides between vertices are not checked against quay
        corners).
    """
    o = np.asarray(outline, dtype=float)
    c, s = math.cos(psi), math.sin(psi)
    px = x + c * o[:, 0] - s * o[:, 1]
    py = y + s * o[:, 0] + c * o[:, 1]
    return float(np.min(quay.clearance(np.column_stack([px, py]))))
