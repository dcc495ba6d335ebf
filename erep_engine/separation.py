"""Keeping the relay clear of the FAPs: distances to points and segments, the nearest clear point.

FAPs are aircraft too: the relay keeps at least ``min_separation_m`` from each of them in 3-D,
at the hover point Pc and all along its loop (docs/geometry.md states the rules). When Pc is too
close, the hover point is the nearest point of the feasible volume that keeps the separation
(``nearest_clear_point``), found exactly among a finite set of candidates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import Delaunay, QhullError, cKDTree

__all__ = [
    "hole_entry",
    "nearest_clear_point",
    "point_clearance",
    "segment_clearance",
]

FloatArray = npt.NDArray[np.float64]


def point_clearance(points: FloatArray, faps: FloatArray) -> FloatArray:
    """Distance [m] from each point (k, 3) to its nearest FAP (n, 3).

    >>> point_clearance(np.array([[3.0, 4.0, 0.0]]), np.zeros((1, 3))).tolist()
    [5.0]
    """
    diff = points[:, None, :] - faps[None, :, :]
    result: FloatArray = np.sqrt(np.min(np.sum(diff * diff, axis=2), axis=1))
    return result


def segment_clearance(starts: FloatArray, ends: FloatArray, faps: FloatArray) -> FloatArray:
    """Smallest distance [m] from each segment (starts[k] to ends[k], 3-D) to any FAP.

    >>> segment_clearance(np.array([[-1.0, 1, 0]]), np.array([[1.0, 1, 0]]), np.zeros((1, 3)))
    array([1.])
    >>> segment_clearance(np.zeros((1, 3)), np.zeros((1, 3)), np.array([[0.0, 2, 0]]))
    array([2.])
    """
    seg = ends - starts  # (k, 3)
    rel = faps[None, :, :] - starts[:, None, :]  # (k, n, 3)
    length2 = np.sum(seg * seg, axis=1)[:, None]  # (k, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(length2 > 0, np.sum(rel * seg[:, None, :], axis=2) / length2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    nearest = starts[:, None, :] + t[..., None] * seg[:, None, :]
    diff = faps[None, :, :] - nearest
    result: FloatArray = np.sqrt(np.min(np.sum(diff * diff, axis=2), axis=1))
    return result


def hole_entry(
    origin: FloatArray, direction: tuple[float, float], faps: FloatArray, separation: float
) -> float:
    """Distance along a horizontal ray from ``origin`` (x, y, z) at which it first comes within
    ``separation`` of a FAP (``inf`` if never; 0 if it starts inside or heads into one at once).

    >>> hole_entry(np.array([0.0, 0, 0]), (1.0, 0.0), np.array([[10.0, 0, 1]]), 2.0)
    8.267949192431123
    """
    if separation <= 0:
        return float("inf")
    dz2 = (faps[:, 2] - origin[2]) ** 2
    h2 = separation**2 - dz2  # squared radius of each FAP's hole in this plane
    fx, fy = origin[0] - faps[:, 0], origin[1] - faps[:, 1]
    ux, uy = direction
    b = fx * ux + fy * uy
    c = fx * fx + fy * fy - h2
    disc = b * b - c
    hit = (h2 > 0) & (disc > 0)
    with np.errstate(invalid="ignore"):
        t_in = -b - np.sqrt(np.where(hit, disc, 0.0))
        t_out = -b + np.sqrt(np.where(hit, disc, 0.0))
    ahead = hit & (t_out > 1e-12)
    if not np.any(ahead):
        return float("inf")
    return float(max(np.min(t_in[ahead]), 0.0))


#: A separation below this [m] counts as none: positions are not known that finely, and its
#: square underflows.
_NEGLIGIBLE_M = 1e-9

#: Relative slack of the clear and inside tests on candidate points: a point on a boundary passes.
_REL_TOL = 1e-9

#: Points tried round the horizon of a separation sphere centred on the point being cleared
#: (every point of that sphere is equally near): east first, counter-clockwise.
_HORIZON = 64

#: Separation spheres up to which every pair and triple of them is tried; above, only the edges
#: and triangles of the FAPs' Delaunay triangulation (the only ones that can hold a clear point).
_ALL_PAIRS_UP_TO = 24

#: Candidates validated in the first batch (nearest first); each next batch is four times larger.
_FIRST_BATCH = 64


def nearest_clear_point(
    point: FloatArray,
    centres: FloatArray,
    radii: FloatArray,
    separation: float,
    *,
    in_plane: bool = False,
) -> FloatArray | None:
    """The point of the feasible volume nearest ``point`` that keeps ``separation`` [m] from
    every FAP; ``point`` itself when it already does (or the separation is below 1 nm);
    ``None`` when no point of the volume does.

    The volume is the intersection of the balls (``centres`` (n, 3), ``radii`` (n,)) with z >= 0,
    and ``point`` must lie in it. With ``in_plane`` the search keeps to the horizontal plane
    through ``point``. Exact (docs/geometry.md): since the volume is convex and holds ``point``,
    the nearest clear point lies on a separation sphere; it is the radial projection of ``point``
    onto one, or the nearest point of a circle where one meets another surface (a separation
    sphere, a ball's sphere, the ground), or a point where three surfaces meet. The nearest of
    these that is clear and inside the volume wins; among equally near ones, the one of the
    smallest height change, then the easternmost, the northernmost, the lowest.

    Two FAPs 1 m apart, 2 m separation: straight out of both balls, sideways (sqrt(4 - 1/4) m):

    >>> faps = np.array([[0.0, 0, 10], [1.0, 0, 10]])
    >>> q = nearest_clear_point(np.array([0.5, 0, 10]), faps, np.array([30.0, 30]), 2.0)
    >>> np.round(q, 6).tolist(), round(float(np.linalg.norm(q - [0.5, 0, 10])), 6)
    ([0.5, 1.936492, 10.0], 1.936492)

    On a FAP (every point of its sphere is as near): east, in the plane; none if the volume is
    too small:

    >>> nearest_clear_point(np.zeros(3), np.zeros((1, 3)), np.array([5.0]), 2.0).tolist()
    [2.0, 0.0, 0.0]
    >>> nearest_clear_point(np.zeros(3), np.zeros((1, 3)), np.array([1.5]), 2.0) is None
    True
    """
    if separation <= _NEGLIGIBLE_M or np.all(np.linalg.norm(centres - point, axis=1) >= separation):
        return point
    search = _Search(point, centres, radii, separation, in_plane)
    found: list[tuple[FloatArray, FloatArray]] = []
    bound = math.inf
    for stage in (search.radial, search.circles, search.triples):
        q, d = stage(bound)
        best = search.pick(q, d, bound)
        if best is not None:
            found.append(best)
            bound = min(bound, float(best[1][0]))
    if not found:
        return None
    q = np.concatenate([f[0] for f in found])
    d = np.concatenate([f[1] for f in found])
    near = d <= float(np.min(d)) + search.tie
    q = q[near]
    level = np.abs(q[:, 2]) <= float(np.min(np.abs(q[:, 2]))) + search.tie
    q = q[level]
    best_q = q[np.lexsort((q[:, 2], -q[:, 1], -q[:, 0]))[0]] + point
    if in_plane or abs(best_q[2] - point[2]) < 1e-9:
        best_q[2] = point[2]
    best_q[2] = max(best_q[2], 0.0)
    result: FloatArray = best_q
    return result


class _Search:
    """The candidate points of ``nearest_clear_point``, in coordinates centred on the point.

    Surfaces are ``a |x|^2 + g . x + h = 0`` (a = 1: a sphere, a = 0: a plane), indexed
    separation spheres first (repeated FAPs once), then the balls' spheres, then the planes
    bounding the volume (the ground; with ``in_plane``, the plane of the point from both sides).
    A circle is a separation sphere met by a later surface: the plane ``n . x = e`` it lies in
    is their difference.
    """

    def __init__(
        self,
        point: FloatArray,
        centres: FloatArray,
        radii: FloatArray,
        separation: float,
        in_plane: bool,
    ) -> None:
        local = np.asarray(centres, dtype=float) - point  # centred: no cancellation far away
        self.s = float(separation)
        self.tie = 1e-9 * (1 + self.s)
        self.seps = np.unique(local, axis=0)
        self.tree = cKDTree(self.seps)
        self.delaunay = _delaunay(self.seps) if self.seps.shape[0] > _ALL_PAIRS_UP_TO else None
        self.ball_c = local
        self.ball_r = np.asarray(radii, dtype=float)
        # r_i - |c_i|: the radius about the point (the origin here) that ball i holds all round
        self.ball_reach = self.ball_r - np.linalg.norm(local, axis=1)
        self.box_lo = np.max(local - self.ball_r[:, None], axis=0)  # the volume's bounding box
        self.box_hi = np.min(local + self.ball_r[:, None], axis=0)
        self.box_lo[2] = max(self.box_lo[2], -float(point[2]))
        if in_plane:
            self.box_lo[2] = self.box_hi[2] = 0.0
        up = np.array([0.0, 0.0, 1.0])
        if in_plane:
            self.normals, self.offsets = np.array([-up, up]), np.zeros(2)
        else:  # z >= 0, i.e. -z <= the point's height
            self.normals, self.offsets = np.array([-up]), np.array([float(point[2])])
        m, n = self.seps.shape[0], local.shape[0]
        self.m, self.n = m, n
        self.a = np.concatenate([np.ones(m + n), np.zeros(self.offsets.size)])
        self.g = np.concatenate([-2 * self.seps, -2 * local, self.normals])
        self.h = np.concatenate(
            [
                np.sum(self.seps**2, axis=1) - self.s**2,
                np.sum(local**2, axis=1) - self.ball_r**2,
                -self.offsets,
            ]
        )
        self.lower = np.abs(np.linalg.norm(self.seps, axis=1) - self.s)  # nearest on each sphere
        empty = np.empty(0, dtype=np.intp)
        self.edge_i, self.edge_x, self.edge_low = empty, empty, np.empty(0)
        self.edge_n, self.edge_e = np.empty((0, 3)), np.empty(0)

    # -- validity -------------------------------------------------------------------------
    def valid(self, q: FloatArray) -> npt.NDArray[np.bool_]:
        """Whether each point keeps the separation and lies in the volume (with slack)."""
        gap, _ = self.tree.query(q)
        ok = np.asarray(gap >= self.s * (1 - _REL_TOL))
        ok &= np.all(q @ self.normals.T <= self.offsets + _REL_TOL * (1 + np.abs(self.offsets)), 1)
        if not np.any(ok):
            return ok
        reach = float(np.max(np.linalg.norm(q, axis=1)))
        # A ball holding the ball of radius reach about the point holds every candidate.
        tight = np.flatnonzero(self.ball_reach <= reach * (1 + _REL_TOL))
        rows = np.flatnonzero(ok)
        for start in range(0, tight.size, 256):
            k = tight[start : start + 256]
            diff = q[rows, None, :] - self.ball_c[k]
            inside = np.sum(diff * diff, axis=2) <= (self.ball_r[k] * (1 + _REL_TOL)) ** 2
            rows = rows[np.all(inside, axis=1)]
        result = np.zeros(q.shape[0], dtype=bool)
        result[rows] = True
        return result

    def pick(
        self, q: FloatArray, d: FloatArray, bound: float
    ) -> tuple[FloatArray, FloatArray] | None:
        """The valid candidates within ``tie`` of the nearest valid one (nearest first), among
        those nearer than ``bound``; validated nearest first, in growing batches."""
        keep = np.flatnonzero(d < bound + self.tie)
        order = keep[np.argsort(d[keep], kind="stable")]
        start, size = 0, _FIRST_BATCH
        while start < order.size:
            batch = order[start : start + size]
            ok = self.valid(q[batch])
            if np.any(ok):
                first = int(np.argmax(ok))
                limit = d[batch[first]] + self.tie
                stop = int(np.searchsorted(d[order], limit, side="right"))
                rest = order[start + size : stop]
                chosen = np.concatenate([batch[first:][ok[first:]], rest[self.valid(q[rest])]])
                chosen = chosen[d[chosen] <= limit]
                return q[chosen], d[chosen]
            start, size = start + size, 4 * size
        return None

    # -- candidates -----------------------------------------------------------------------
    def radial(self, bound: float) -> tuple[FloatArray, FloatArray]:
        """The nearest point of each separation sphere: the radial projection of the point."""
        norm = np.linalg.norm(self.seps, axis=1)
        far = norm > 1e-12 * (1 + self.s)
        c = self.seps[far]
        q = c - self.s * c / norm[far, None]
        d = self.lower[far]
        if not np.all(far):  # the point is a FAP: all of that sphere is as near
            angle = 2 * np.pi * np.arange(_HORIZON) / _HORIZON
            ring = np.column_stack([np.cos(angle), np.sin(angle), np.zeros(_HORIZON)])
            ring = np.concatenate([ring, [[0.0, 0, 1], [0.0, 0, -1]]]) * self.s
            q, d = np.concatenate([q, ring]), np.concatenate([d, np.full(ring.shape[0], self.s)])
        return q, d

    def circles(self, bound: float) -> tuple[FloatArray, FloatArray]:
        """The nearest point(s) of each circle on a separation sphere that can hold a point
        nearer than ``bound``; keeps the circles for ``triples``."""
        s, m, n = self.s, self.m, self.n
        live = self.lower < bound + self.tie
        pairs = self.tree.query_pairs(2 * s * (1 + _REL_TOL), output_type="ndarray")
        if self.delaunay is not None and pairs.size:
            pairs = pairs[_member(pairs[:, 0] * m + pairs[:, 1], self.delaunay[0])]
        pairs = pairs[live[pairs[:, 0]] & live[pairs[:, 1]]] if pairs.size else pairs
        ei, ex = [pairs[:, 0].astype(np.intp)], [pairs[:, 1].astype(np.intp)]
        seps = np.flatnonzero(live)
        # A ball's sphere matters only within bound of the point, and where it cuts a sphere.
        # A ball holding the volume's bounding box (its farthest corner) bounds nothing.
        corners = np.array(np.meshgrid(*zip(self.box_lo, self.box_hi, strict=True))).reshape(3, -1)
        farthest = np.max(np.linalg.norm(self.ball_c[:, :, None] - corners[None], axis=1), axis=1)
        near_balls = np.flatnonzero(
            (self.ball_reach < bound + self.tie) & (farthest >= self.ball_r * (1 - _REL_TOL))
        )
        for start in range(0, seps.size, 256):
            j = seps[start : start + 256]
            dist = np.linalg.norm(self.seps[j, None, :] - self.ball_c[near_balls], axis=2)
            r = self.ball_r[near_balls]
            cut = (dist > 1e-12) & (dist >= np.abs(r - s) * (1 - _REL_TOL)) & (dist <= r + s)
            jj, kk = np.nonzero(cut)
            ei.append(j[jj])
            ex.append(m + near_balls[kk])
        height = self.seps[seps] @ self.normals.T - self.offsets  # signed distance to each plane
        jj, pp = np.nonzero(np.abs(height) <= s)
        ei.append(seps[jj])
        ex.append(m + n + pp)
        edge_i, edge_x = np.concatenate(ei), np.concatenate(ex)
        # The circle's plane: surface x minus (a_x times) sphere i.
        normal = self.g[edge_x] - self.a[edge_x, None] * self.g[edge_i]
        rhs = -(self.h[edge_x] - self.a[edge_x] * self.h[edge_i])
        nn2 = np.sum(normal * normal, axis=1)
        good = nn2 > 1e-24
        edge_i, edge_x, normal, rhs, nn2 = _kept(good, edge_i, edge_x, normal, rhs, nn2)
        c = self.seps[edge_i]
        offset = (rhs - np.sum(normal * c, axis=1)) / nn2
        centre = c + offset[:, None] * normal  # the circle's centre
        rho2 = s * s - offset * offset * nn2
        good = rho2 >= -(s * s) * 1e-12
        edge_i, edge_x, normal, rhs, nn2, centre = _kept(
            good, edge_i, edge_x, normal, rhs, nn2, centre
        )
        rho = np.sqrt(np.maximum(rho2[good], 0.0))
        unit = normal / np.sqrt(nn2)[:, None]
        good = self._useful(centre, rho, unit)
        edge_i, edge_x, normal, rhs, nn2, centre, rho, unit = _kept(
            good, edge_i, edge_x, normal, rhs, nn2, centre, rho, unit
        )
        foot = (rhs / nn2)[:, None] * normal  # the point projected on the circle's plane
        v = foot - centre
        vn = np.linalg.norm(v, axis=1)
        regular = vn > 1e-12 * (1 + s)
        q = [centre[regular] + (rho[regular] / vn[regular])[:, None] * v[regular]]
        owner = [np.flatnonzero(regular)]
        odd = np.flatnonzero(~regular)  # the point is on the circle's axis: all of it is as near
        if odd.size:
            u = unit[odd]
            slope = np.array([0.0, 0, 1]) - u[:, 2:3] * u  # up, within the circle's plane
            tilt = np.linalg.norm(slope, axis=1)
            flat = tilt < 1e-12
            east = np.array([1.0, 0, 0]) - u[:, 0:1] * u
            along = np.where(flat[:, None], east, slope)
            along /= np.linalg.norm(along, axis=1)[:, None]
            side = np.cross(u, along)
            level = np.where(
                flat, 1.0, np.clip(-centre[odd, 2] / np.maximum(rho[odd] * tilt, 1e-300), -1, 1)
            )
            across = np.sqrt(1 - level * level)
            for sign in (1.0, -1.0):
                q.append(
                    centre[odd]
                    + rho[odd, None] * (level[:, None] * along + sign * across[:, None] * side)
                )
                owner.append(odd)
        points, owners = np.concatenate(q), np.concatenate(owner)
        dist = np.linalg.norm(points, axis=1)
        low = np.full(edge_i.size, np.inf)
        np.minimum.at(low, owners, dist)
        self.edge_i, self.edge_x, self.edge_low = edge_i, edge_x, low
        self.edge_n, self.edge_e = normal, rhs
        return points, dist

    def _useful(
        self, centre: FloatArray, rho: FloatArray, unit: FloatArray
    ) -> npt.NDArray[np.bool_]:
        """Whether each circle (centre, radius, unit normal) may hold a valid point: it is not
        wholly outside the volume's bounding box or a ball, nor wholly inside a separation ball
        (of the FAPs nearest its centre)."""
        spread = rho[:, None] * np.sqrt(np.maximum(1 - unit * unit, 0.0))  # extent along x, y, z
        slack = _REL_TOL * (1 + self.ball_r.max())
        keep: npt.NDArray[np.bool_] = np.all(centre - spread <= self.box_hi + slack, axis=1)
        keep &= np.all(centre + spread >= self.box_lo - slack, axis=1)

        def reach(points: FloatArray, rows: npt.NDArray[np.intp]) -> tuple[FloatArray, FloatArray]:
            """Nearest and farthest squared distance from each point (k, n, 3) to circle rows."""
            w = points - centre[rows, None, :]
            wn = np.sum(w * unit[rows, None, :], axis=2)
            wt = np.sqrt(np.maximum(np.sum(w * w, axis=2) - wn * wn, 0.0))
            r = rho[rows, None]
            return wn * wn + (wt - r) ** 2, wn * wn + (wt + r) ** 2

        # The balls whose spheres pass nearest the point first: most circles outside the volume
        # are outside one of them, and only the circles left meet the next, larger block.
        order = np.argsort(self.ball_reach)
        rows = np.flatnonzero(keep)
        start, size = 0, 16
        while start < order.size and rows.size:
            balls = order[start : start + size]
            limit = (self.ball_r[balls] * (1 + _REL_TOL)) ** 2
            inside = np.ones(rows.size, dtype=bool)
            for first in range(0, rows.size, 2048):
                near, _ = reach(self.ball_c[None, balls, :], rows[first : first + 2048])
                inside[first : first + 2048] = np.all(near <= limit, axis=1)
            rows = rows[inside]
            start, size = start + size, 4 * size
        keep[:] = False
        keep[rows] = True
        rows = np.flatnonzero(keep)
        if rows.size:
            k = min(16, self.m)
            _, found = self.tree.query(centre[rows], k=k)
            idx = np.asarray(found, dtype=np.intp).reshape(rows.size, k)
            _, far = reach(self.seps[idx], rows)
            keep[rows[np.any(far < (self.s * (1 - _REL_TOL)) ** 2, axis=1)]] = False
        return keep

    def triples(self, bound: float) -> tuple[FloatArray, FloatArray]:
        """The points where a separation sphere meets two more surfaces, on circles that can
        hold a point nearer than ``bound``."""
        live = np.flatnonzero(self.edge_low < bound + self.tie)
        if live.size < 2:
            return np.empty((0, 3)), np.empty(0)
        ei, ex = self.edge_i[live], self.edge_x[live]
        order = np.lexsort((ex, ei))
        live, ei, ex = live[order], ei[order], ex[order]
        # Pairs of circles on the same sphere i (its smallest-index surface) with x < y.
        block_end = np.searchsorted(ei, ei, side="right")
        later = block_end - np.arange(ei.size) - 1
        first = np.repeat(np.arange(ei.size), later)
        second = first + 1 + np.arange(first.size) - np.repeat(np.cumsum(later) - later, later)
        x, y = ex[first], ex[second]
        # When x is a separation sphere, its circle with y must be live too.
        total = self.a.size
        codes = np.sort(ei.astype(np.int64) * total + ex)
        wanted = x.astype(np.int64) * total + y
        keep = (x >= self.m) | _member(wanted, codes)
        if self.delaunay is not None:  # three separation spheres: a Delaunay triangle
            three = keep & (y < self.m)
            m = np.int64(self.m)
            code = (ei[first[three]] * m + x[three]) * m + y[three]
            keep[three] = _member(code, self.delaunay[1])
        first, second = first[keep], second[keep]
        n1, e1 = self.edge_n[live[first]], self.edge_e[live[first]]
        n2, e2 = self.edge_n[live[second]], self.edge_e[live[second]]
        c = self.seps[ei[first]]
        u = np.cross(n1, n2)
        uu = np.sum(u * u, axis=1)
        scale = np.sum(n1 * n1, axis=1) * np.sum(n2 * n2, axis=1)
        ok = uu > 1e-20 * scale  # parallel planes: no line
        n1, e1, n2, e2, c, u, uu = n1[ok], e1[ok], n2[ok], e2[ok], c[ok], u[ok], uu[ok]
        base = (e1[:, None] * np.cross(n2, u) + e2[:, None] * np.cross(u, n1)) / uu[:, None]
        direction = u / np.sqrt(uu)[:, None]
        w = base - c
        b = np.sum(w * direction, axis=1)
        disc = b * b - (np.sum(w * w, axis=1) - self.s**2)
        meet = disc >= -1e-12 * self.s**2
        root = np.sqrt(np.maximum(disc[meet], 0.0))[:, None]
        base, direction, b = base[meet], direction[meet], b[meet, None]
        points = np.concatenate([base + (-b + root) * direction, base + (-b - root) * direction])
        return points, np.linalg.norm(points, axis=1)


def _kept(mask: npt.NDArray[np.bool_], *arrays: npt.NDArray[Any]) -> tuple[npt.NDArray[Any], ...]:
    """Each of ``arrays`` (parallel along their first axis) where ``mask`` holds."""
    return tuple(a[mask] for a in arrays)


def _member(
    codes: npt.NDArray[np.int64], sorted_codes: npt.NDArray[np.int64]
) -> npt.NDArray[np.bool_]:
    """Whether each code is in ``sorted_codes`` (sorted, non-empty or empty)."""
    if sorted_codes.size == 0:
        return np.zeros(codes.shape, dtype=bool)
    at = np.minimum(np.searchsorted(sorted_codes, codes), sorted_codes.size - 1)
    result: npt.NDArray[np.bool_] = sorted_codes[at] == codes
    return result


def _delaunay(points: FloatArray) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Edges (i m + j, i < j) and triangles ((i m + j) m + k, i < j < k) of the Delaunay
    triangulation of ``points`` (m, 3), as sorted codes.

    A clear point on the separation spheres of FAPs i and j (and k) is the centre of a ball of
    radius min_separation_m with those FAPs on its surface and none inside: an empty ball, so
    they span a face of the Delaunay subdivision, which every Delaunay triangulation refines.
    Points in a plane or on a line are joggled (Qhull's QJ), which keeps those faces.
    """
    try:
        simplices = Delaunay(points).simplices
    except QhullError:
        simplices = Delaunay(points, qhull_options="QJ").simplices
    simplices = np.sort(simplices.astype(np.int64), axis=1)
    m = np.int64(points.shape[0])
    a, b = np.triu_indices(4, k=1)
    edges = np.unique(simplices[:, a] * m + simplices[:, b])
    faces = [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]
    triangles = np.unique(
        np.concatenate(
            [(simplices[:, i] * m + simplices[:, j]) * m + simplices[:, k] for i, j, k in faces]
        )
    )
    return edges, triangles
