"""Continuous loops inside the feasible volume: inscribed circles and stadiums, as dense polylines.

The feasible volume is an intersection of balls (centre C_i, radius r_i), minus the separation
ball (radius ``sep``) of every FAP. A level circle of centre c, radius b at height z lies inside
ball i when its farthest point does, (|c - c_i| + b)^2 + (z - z_i)^2 <= r_i^2, and clear of FAP j
when its nearest point is, (| |c - f_j| - b |)^2 + (z - z_j)^2 >= sep^2 (the FAP may sit inside the
loop). The largest such circle is a small nonlinear program (the containment part is convex: its
right-hand sides are concave), solved by SLSQP from the Chebyshev-like start at Pc.

A stadium (the boundary of a segment [p1, p2] swept by a disc of radius b) lies inside a ball when
both ends' circles do (the ball's slice is convex), and clear of a FAP when the distance from the
FAP to the segment, in place of |c - f_j|, satisfies the same test. Its ends therefore lie in the
slice's disc intersection shrunk by b: the longest segment there is that convex set's diameter,
the longest chord between opposite support points.

Polylines have their vertices on the curve, at most 1 m apart and at most 10 degrees of turn each;
chords of a convex curve stay inside it (hence inside every ball), and bulge inwards by at most the
sagitta b (1 - cos(dtheta / 2)) < ``SAGITTA_MARGIN_M``, the margin kept from a FAP inside the loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize

from erep_engine.region import Discs, support_points
from erep_engine.separation import point_clearance, segment_clearance

__all__ = [
    "MAX_CHORD_M",
    "MAX_TURN_DEG",
    "SAGITTA_MARGIN_M",
    "CurveSamples",
    "Stadium",
    "ellipse_samples",
    "largest_circle",
    "longest_stadium",
    "polyline_inside",
    "stadium_samples",
]

FloatArray = npt.NDArray[np.float64]

#: Longest chord of a loop's polyline [m] and largest turn at one of its vertices [deg].
MAX_CHORD_M = 1.0
MAX_TURN_DEG = 10.0

#: Margin [m] kept from separation balls and ball surfaces: above the largest sagitta of a chord
#: (0.022 m at b = 5.7 m with the limits above).
SAGITTA_MARGIN_M = 0.03


@dataclass(frozen=True)
class Stadium:
    """A level stadium at height ``z``: the segment ``p1`` - ``p2`` (2,) swept by radius ``b``;
    a circle when p1 = p2."""

    p1: FloatArray
    p2: FloatArray
    b: float
    z: float

    @property
    def straight_m(self) -> float:
        return float(np.linalg.norm(self.p2 - self.p1))

    @property
    def kind(self) -> str:
        return "circle" if self.straight_m <= 1e-9 * (1 + self.b) else "stadium"

    @property
    def length_m(self) -> float:
        return 2 * math.pi * self.b + 2 * self.straight_m


@dataclass(frozen=True)
class CurveSamples:
    """A closed curve sampled at its polyline's vertices: ``points`` (k + 1, 3), the last equal to
    the first; unit ``tangents`` and left ``normals`` (k + 1, 3) and signed ``curvature`` (k + 1,)
    [1/m] of the curve at each vertex (positive: turning left)."""

    kind: str
    points: FloatArray
    tangents: FloatArray
    normals: FloatArray
    curvature: FloatArray


def _ball_margin(radii: FloatArray) -> FloatArray:
    return SAGITTA_MARGIN_M * 1e-3 + 1e-9 * radii


def _start_radii(
    xy: FloatArray, z: float, centres: FloatArray, radii: FloatArray, sep: float
) -> FloatArray:
    """For circle centres ``xy`` (k, 2) at height ``z``: the largest radius inside every disc of
    the slice that is clear of every separation hole, either passing outside it or enclosing it
    (the brute-force answer at those centres; 0 where none)."""
    rho = np.sqrt(np.maximum(radii**2 - (z - centres[:, 2]) ** 2, 0.0))
    d = np.linalg.norm(xy[:, None, :] - centres[None, :, :2], axis=2)
    r = np.min(rho[None, :] - d, axis=1)
    h2 = sep * sep - (z - centres[:, 2]) ** 2
    hole = np.sqrt(np.maximum(h2, 0.0))
    for j in np.flatnonzero(h2 > 0):
        enclosed = r >= d[:, j] + hole[j]
        r = np.where(enclosed, r, np.minimum(r, d[:, j] - hole[j]))
    radius: FloatArray = np.maximum(r, 0.0)
    return radius


#: Side of the grid of circle centres tried before SLSQP polishes the best (a non-convex
#: problem: a circle may pass beside a FAP's separation hole or enclose it).
_GRID_SIDE = 31


def _grid_starts(
    z: float, centres: FloatArray, radii: FloatArray, sep: float, keep: int = 3
) -> list[FloatArray]:
    """The ``keep`` best circles (x, y, z, b) with centres on a grid over the slice at ``z``."""
    rho = np.sqrt(np.maximum(radii**2 - (z - centres[:, 2]) ** 2, 0.0))
    lo = np.max(centres[:, :2] - rho[:, None], axis=0)
    hi = np.min(centres[:, :2] + rho[:, None], axis=0)
    if np.any(hi <= lo):
        return []
    gx, gy = np.meshgrid(*(np.linspace(lo[k], hi[k], _GRID_SIDE) for k in range(2)))
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    r = _start_radii(xy, z, centres, radii, sep)
    order = np.argsort(-r)[:keep]
    return [np.array([xy[k, 0], xy[k, 1], z, r[k]]) for k in order if r[k] > 0]


def largest_circle(
    centres: FloatArray,
    radii: FloatArray,
    separation: float,
    start: FloatArray,
) -> Stadium | None:
    """The largest level circle inside every ball and clear of every FAP's separation ball (its
    centre and height free), by SLSQP from ``start`` (x, y, z), a point of the volume.

    ``None`` when no circle of positive radius is found.

    >>> c = largest_circle(np.array([[0.0, 0, 10]]), np.array([5.0]), 0.0, np.array([1.0, 1, 9]))
    >>> round(c.b, 4), np.abs(np.round(c.p1, 4)).tolist(), round(c.z, 4)
    (5.0, [0.0, 0.0], 10.0)
    >>> two = np.array([[0.0, 0, 5], [6.0, 0, 5]])
    >>> lens = largest_circle(two, np.array([5.0, 5.0]), 0.0, np.array([3.0, 0, 5]))
    >>> round(lens.b, 4), np.round(lens.p1, 4).tolist()
    (2.0, [3.0, 0.0])
    """
    margin = _ball_margin(radii)
    sep = separation + SAGITTA_MARGIN_M if separation > 0 else 0.0
    lo = max(float(np.max(centres[:, 2] - radii)), 0.0)
    hi = float(np.min(centres[:, 2] + radii))
    if hi < lo:
        return None
    # A FAP whose separation ball misses some range ball misses the volume: its hole is moot.
    # With no hole left the problem is convex and one start (Pc) reaches the optimum.
    gaps = np.linalg.norm(centres[:, None, :] - centres[None, :, :], axis=2)
    holes = np.flatnonzero(np.all(gaps < radii[None, :] + sep, axis=1) if sep > 0 else [])
    fap = centres[holes]
    if holes.size == 0:
        sep = 0.0

    def inside(v: FloatArray) -> FloatArray:  # r_i^2 - (|c - c_i| + b)^2 - (z - z_i)^2 >= 0
        d = np.hypot(v[0] - centres[:, 0], v[1] - centres[:, 1])
        out: FloatArray = (radii - margin) ** 2 - (d + v[3]) ** 2 - (v[2] - centres[:, 2]) ** 2
        return out

    def inside_jac(v: FloatArray) -> FloatArray:
        dx, dy = v[0] - centres[:, 0], v[1] - centres[:, 1]
        d = np.maximum(np.hypot(dx, dy), 1e-12)
        g = -2 * (d + v[3])
        return np.column_stack([g * dx / d, g * dy / d, -2 * (v[2] - centres[:, 2]), g])

    def clear(v: FloatArray) -> FloatArray:  # (|c - f_j| - b)^2 + (z - z_j)^2 - sep^2 >= 0
        d = np.hypot(v[0] - fap[:, 0], v[1] - fap[:, 1])
        out: FloatArray = (d - v[3]) ** 2 + (v[2] - fap[:, 2]) ** 2 - sep * sep
        return out

    def clear_jac(v: FloatArray) -> FloatArray:
        dx, dy = v[0] - fap[:, 0], v[1] - fap[:, 1]
        d = np.maximum(np.hypot(dx, dy), 1e-12)
        g = 2 * (d - v[3])
        return np.column_stack([g * dx / d, g * dy / d, 2 * (v[2] - fap[:, 2]), -g])

    constraints = [{"type": "ineq", "fun": inside, "jac": inside_jac}]
    if sep > 0:
        constraints.append({"type": "ineq", "fun": clear, "jac": clear_jac})
    z0 = min(max(float(start[2]), lo), hi)
    rho = np.sqrt(np.maximum(radii**2 - (z0 - centres[:, 2]) ** 2, 0.0))
    b0 = max(float(np.min(rho - np.hypot(start[0] - centres[:, 0], start[1] - centres[:, 1]))), 0)
    starts = [np.array([start[0], start[1], z0, b0])]
    best = _polish(starts, centres, radii, margin, sep, (lo, hi), constraints, clear, False)
    if best is not None and sep == 0:
        return best
    starts = _grid_starts(z0, centres, radii - margin, sep)
    found = _polish(starts, centres, radii, margin, sep, (lo, hi), constraints, clear, True)
    if found is not None and (best is None or found.b > best.b):
        best = found
    return best


def _polish(
    starts: list[FloatArray],
    centres: FloatArray,
    radii: FloatArray,
    margin: FloatArray,
    sep: float,
    heights: tuple[float, float],
    constraints: list[dict[str, object]],
    clear: Callable[[FloatArray], FloatArray],
    as_is: bool,
) -> Stadium | None:
    """The largest circle SLSQP reaches from any of ``starts`` (x, y, z, b), or (``as_is``,
    grid starts) that a start itself is; None if none fits."""
    lo, hi = heights
    best: Stadium | None = None
    for x0 in starts:
        result = minimize(
            lambda v: -float(v[3]),
            x0,
            jac=lambda v: np.array([0.0, 0.0, 0.0, -1.0]),
            method="SLSQP",
            bounds=[(None, None), (None, None), (lo, hi), (0.0, None)],
            constraints=constraints,
            options={"ftol": 1e-10, "maxiter": 100},
        )
        v = _fitted(np.asarray(result.x, dtype=float), centres, radii, margin, sep, clear)
        if v is None and x0[3] > 0 and as_is:  # a grid start fits as it is
            v = _fitted(x0.copy(), centres, radii, margin, sep, clear)
        if v is not None and (best is None or v[3] > best.b):
            best = Stadium(v[:2].copy(), v[:2].copy(), float(v[3]), float(v[2]))
    return best


def _fitted(
    v: FloatArray,
    centres: FloatArray,
    radii: FloatArray,
    margin: FloatArray,
    sep: float,
    clear: Callable[[FloatArray], FloatArray],
) -> FloatArray | None:
    """The circle ``v`` (x, y, z, b) with its radius cut to what truly fits (SLSQP may stop a
    hair outside); None if nothing fits."""
    reach2 = (radii - margin) ** 2 - (v[2] - centres[:, 2]) ** 2
    if np.any(reach2 <= 0):
        return None
    d = np.hypot(v[0] - centres[:, 0], v[1] - centres[:, 1])
    v[3] = min(v[3], float(np.min(np.sqrt(reach2) - d)))
    # (a hair inside the separation margin is fine: the polyline is checked exactly later)
    if v[3] <= 0 or (sep > 0 and np.min(clear(v)) < -1e-6):
        return None
    return v


def _segment_distance(p1: FloatArray, p2: FloatArray, points: FloatArray) -> FloatArray:
    """Horizontal distance from each of ``points`` (n, 2) to the segment p1 - p2."""
    seg = p2 - p1
    length2 = float(seg @ seg)
    t = np.zeros(points.shape[0]) if length2 == 0 else (points - p1) @ seg / length2
    nearest = p1 + np.clip(t, 0.0, 1.0)[:, None] * seg
    dist: FloatArray = np.linalg.norm(points - nearest, axis=1)
    return dist


def _stadium_fits(
    shape: Stadium, centres: FloatArray, radii: FloatArray, separation: float
) -> bool:
    """Whether the stadium is inside every ball and clear of every separation ball (exact)."""
    dz = shape.z - centres[:, 2]
    margin = _ball_margin(radii)
    for p in (shape.p1, shape.p2):
        d = np.hypot(p[0] - centres[:, 0], p[1] - centres[:, 1])
        if np.any((d + shape.b) ** 2 + dz * dz > (radii - margin) ** 2):
            return False
    if separation > 0:
        sep = separation + SAGITTA_MARGIN_M
        d = _segment_distance(shape.p1, shape.p2, centres[:, :2])
        if np.any((d - shape.b) ** 2 + dz * dz < sep * sep):
            return False
    return True


def longest_stadium(
    centres: FloatArray,
    radii: FloatArray,
    separation: float,
    z: float,
    b: float,
    directions: int = 36,
) -> Stadium | None:
    """The stadium of radius ``b`` at height ``z`` with the longest straight: its ends are the
    farthest pair of opposite support points of the slice's discs shrunk by b (the diameter of
    that convex set), among ``directions`` directions; ``None`` if it does not fit (a FAP's
    separation ball in the way, or no room for radius b).

    A lens 6 m wide and 12.5 m tall: with b = 2 its ends are 2 sqrt(6^2 - 5^2) apart, along y.

    >>> s = longest_stadium(np.array([[0.0, 0, 0], [10.0, 0, 0]]), np.array([8.0, 8.0]), 0, 0, 2)
    >>> s.kind, round(s.straight_m, 3), np.round(s.p2 - s.p1, 3).tolist()
    ('stadium', 6.633, [0.0, 6.633])
    """
    dz2 = (z - centres[:, 2]) ** 2
    rho2 = radii**2 - dz2
    if np.any(rho2 <= 0):
        return None
    shrunk = np.sqrt(rho2) - b - _ball_margin(radii) - 1e-9
    if np.any(shrunk <= 0):
        return None
    discs = Discs(centres[:, 0].copy(), centres[:, 1].copy(), shrunk)
    angles = np.linspace(0.0, math.pi, directions, endpoint=False)
    u = np.column_stack([np.cos(angles), np.sin(angles)])
    ends = support_points(discs, np.vstack([u, -u]))
    if ends is None:
        return None
    lengths = np.linalg.norm(ends[:directions] - ends[directions:], axis=1)
    # the longest only: when it does not fit, the caller tries another radius or height
    k = int(np.argsort(-lengths)[0])
    shape = Stadium(ends[directions + k].copy(), ends[k].copy(), b, z)
    return shape if _stadium_fits(shape, centres, radii, separation) else None


def _arc(
    centre: FloatArray, radius: float, start: float, sweep: float, z: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Vertices of a counter-clockwise arc (without its end), with the tangents, normals and
    curvature 1/radius there; the angle step keeps chords <= 1 m and turns <= 10 degrees."""
    step = min(math.radians(MAX_TURN_DEG), 2 * math.asin(min(0.5 * MAX_CHORD_M / radius, 1.0)))
    count = max(math.ceil(sweep / step - 1e-9), 1)
    t = start + sweep * np.arange(count) / count
    pts = np.column_stack(
        [centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t), np.full(count, z)]
    )
    tangent = np.column_stack([-np.sin(t), np.cos(t), np.zeros(count)])
    normal = np.column_stack([-np.cos(t), -np.sin(t), np.zeros(count)])
    return pts, tangent, normal, np.full(count, 1.0 / radius)


def _line(
    a: FloatArray, b: FloatArray, z: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Vertices of a straight from a to b (2-D, without b), at most 1 m apart."""
    length = float(np.linalg.norm(b - a))
    count = max(math.ceil(length / MAX_CHORD_M - 1e-9), 1)
    f = np.arange(count)[:, None] / count
    pts = np.column_stack([a + f * (b - a), np.full(count, z)])
    u = (b - a) / length
    tangent = np.tile([u[0], u[1], 0.0], (count, 1))
    normal = np.tile([-u[1], u[0], 0.0], (count, 1))
    return pts, tangent, normal, np.zeros(count)


def _close(kind: str, parts: Sequence[tuple[FloatArray, ...]]) -> CurveSamples:
    p, t, n = (np.vstack([part[j] for part in parts]) for j in range(3))
    k = np.concatenate([part[3] for part in parts])
    return CurveSamples(
        kind,
        np.vstack([p, p[:1]]),
        np.vstack([t, t[:1]]),
        np.vstack([n, n[:1]]),
        np.append(k, k[0]),
    )


def stadium_samples(shape: Stadium) -> CurveSamples:
    """The stadium (or circle) as a closed counter-clockwise polyline with its curve data.

    >>> s = stadium_samples(Stadium(np.zeros(2), np.zeros(2), 10.0, 5.0))
    >>> s.kind, s.points.shape, bool(np.all(np.linalg.norm(np.diff(s.points, axis=0), axis=1) <= 1))
    ('circle', (64, 3), True)
    """
    if shape.kind == "circle":
        return _close("circle", [_arc(shape.p1, shape.b, 0.0, 2 * math.pi, shape.z)])
    u = (shape.p2 - shape.p1) / shape.straight_m
    left = np.array([-u[1], u[0]])
    heading = math.atan2(u[1], u[0])
    b = shape.b
    parts = [
        _line(shape.p1 - b * left, shape.p2 - b * left, shape.z),
        _arc(shape.p2, b, heading - math.pi / 2, math.pi, shape.z),
        _line(shape.p2 + b * left, shape.p1 + b * left, shape.z),
        _arc(shape.p1, b, heading + math.pi / 2, math.pi, shape.z),
    ]
    return _close("stadium", parts)


def ellipse_samples(centre: FloatArray, a: float, b: float, angle: float, z: float) -> CurveSamples:
    """An ellipse of semi-axes a >= b (major axis at ``angle`` [rad]) as a closed polyline.

    >>> e = ellipse_samples(np.zeros(2), 20.0, 10.0, 0.0, 0.0)
    >>> round(float(np.max(e.curvature)), 4), round(float(np.min(e.curvature)), 4)  # a/b^2, b/a^2
    (0.2, 0.025)
    """
    count = 64
    while True:
        t = 2 * math.pi * np.arange(count) / count
        x, y = a * np.cos(t), b * np.sin(t)
        dx, dy = -a * np.sin(t), b * np.cos(t)
        speed = np.hypot(dx, dy)
        curvature = a * b / speed**3
        pts = np.column_stack([x, y])
        chords = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
        heading = np.arctan2(dy, dx)
        turn = np.abs((np.diff(np.append(heading, heading[0])) + math.pi) % (2 * math.pi) - math.pi)
        if np.max(chords) <= MAX_CHORD_M and np.max(turn) <= math.radians(MAX_TURN_DEG) / 2:
            break
        count *= 2
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    p = pts @ rot.T + centre
    tan = np.column_stack([dx, dy]) / speed[:, None] @ rot.T
    nor = np.column_stack([-tan[:, 1], tan[:, 0]])
    zeros = np.zeros((count, 1))
    return _close(
        "ellipse",
        [(np.hstack([p, zeros + z]), np.hstack([tan, zeros]), np.hstack([nor, zeros]), curvature)],
    )


def polyline_inside(
    points: FloatArray, centres: FloatArray, radii: FloatArray, separation: float
) -> bool:
    """Whether every vertex and chord of a polyline (k, 3) is inside every ball and keeps
    ``separation`` from every FAP (the balls' centres), in exact geometry: a chord is inside a
    ball when both ends are (balls are convex); its distance to a FAP is a segment distance."""
    dist = np.linalg.norm(points[:, None, :] - centres[None, :, :], axis=2)
    if np.any(dist > radii * (1 + 1e-12)):
        return False
    if separation <= 0:
        return True
    return bool(
        np.min(point_clearance(points, centres)) >= separation
        and np.min(segment_clearance(points[:-1], points[1:], centres)) >= separation
    )
