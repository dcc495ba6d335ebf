"""The feasible volume on a grid, as the authors' prototype finds it (docs/model.md section 5).

Kept so that results can be compared with the article's: the altitude is the grid layer holding
the most valid points, Pc their mean, and the candidate loops use the extreme rows and columns of
that layer. Vectorised with numpy: one pass over the FAPs, each a whole-block array operation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from erep_engine.errors import InvalidRequestError
from erep_engine.separation import hole_entry
from erep_engine.trajectory import LoopCandidate, loop_points, with_separation

__all__ = ["MAX_GRID_WORK", "GridSlice", "grid_candidates", "grid_slice"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Most grid-point-by-FAP distance tests for one plan (about 7 ns each, so at most about 2 s
#: on the project's 2-core machine): the time guard of grid mode. Memory does not grow with the
#: grid: it is evaluated in blocks, and only each layer's count is kept.
MAX_GRID_WORK = 300_000_000
#: Points per evaluated block: its float64 temporaries (2 MiB) stay in the CPU's cache. Blocks of
#: whole layers of 2 million points and more ran 5-8 times slower per test.
_BLOCK_POINTS = 1 << 18


@dataclass(frozen=True)
class GridSlice:
    """The most populated grid layer: its altitude, points and mean (Pc)."""

    altitude: float
    centre: FloatArray  # Pc (x, y, z): the mean of the layer's valid points
    xs: FloatArray  # the layer's valid points [m]
    ys: FloatArray
    step: float

    @property
    def area(self) -> float:
        """Points times the cell area [m^2]."""
        return float(self.xs.size * self.step**2)


def _axis(lo_union: float, lo: float, hi: float, step: float) -> FloatArray:
    """Lattice coordinates ``lo_union + k step`` that fall within [lo, hi]."""
    k_lo = math.ceil((lo - lo_union) / step - 1e-9)
    k_hi = math.floor((hi - lo_union) / step + 1e-9)
    return lo_union + step * np.arange(k_lo, k_hi + 1, dtype=float)


def grid_slice(centres: FloatArray, radii: FloatArray, step: float) -> GridSlice | None:
    """The prototype's altitude and Pc on a grid of ``step`` metres; ``None`` if no point is valid.

    The lattice starts at min_i(c_i - step floor(r_i / step)) on each axis as in the prototype; only
    its points inside the bounding box of the intersection (and z >= 0) are evaluated. A point is
    valid when it is within r_i of every FAP and is not a FAP's own position (the prototype's rule;
    the separation constrains Pc and the loops, not the choice of the layer: docs/geometry.md).
    Ties between layers: the layer holding the valid point
    with the smallest x, then y, then the lowest layer (the prototype's scan order).

    >>> s = grid_slice(np.array([[0.0, 0, 0]]), np.array([1.0]), 1.0)
    >>> s.altitude, s.xs.size, s.centre.tolist()
    (0.0, 4, [0.0, 0.0, 0.0])
    """
    reach = step * np.floor(radii / step)
    origin = np.min(centres - reach[:, None], axis=0)
    lo = np.max(centres - radii[:, None], axis=0)
    hi = np.min(centres + radii[:, None], axis=0)
    lo[2] = max(lo[2], 0.0)
    axes = [_axis(float(origin[k]), float(lo[k]), float(hi[k]), step) for k in range(3)]
    if any(a.size == 0 for a in axes):
        return None
    size = axes[0].size * axes[1].size * axes[2].size
    if size * radii.size > MAX_GRID_WORK:
        raise InvalidRequestError(
            f"grid_step_m {step:g} gives {size:,} grid points for {radii.size} FAPs, more than "
            f"the {MAX_GRID_WORK:,} point-FAP tests allowed; use a larger grid_step_m or "
            "geometry 'exact'"
        )
    x, y, z = axes
    counts, first = _layer_counts(x, y, z, centres, radii)
    if counts.max() == 0:
        return None
    tied = np.flatnonzero(counts == counts.max())
    # Ties: the first valid point of each tied layer in scan order (x, then y): the smallest wins.
    layer = int(tied[0]) if tied.size == 1 else int(tied[int(np.argmin(first[tied]))])
    ix, iy = np.nonzero(_valid_layer(x, y, z[layer], centres, radii))
    xs, ys = x[ix], y[iy]
    centre = np.array([xs.mean(), ys.mean(), z[layer]])
    return GridSlice(float(z[layer]), centre, xs, ys, step)


def _blocks(nx: int, points_per_x: int) -> list[slice]:
    """Slices of the x axis whose blocks hold at most about ``_BLOCK_POINTS`` points."""
    width = max(1, _BLOCK_POINTS // max(1, points_per_x))
    return [slice(i, min(i + width, nx)) for i in range(0, nx, width)]


def _layer_counts(
    x: FloatArray, y: FloatArray, z: FloatArray, centres: FloatArray, radii: FloatArray
) -> tuple[IntArray, IntArray]:
    """Each layer's number of valid points, and the scan-order index (x major, then y) of its
    first valid one (``x.size * y.size`` when it has none)."""
    counts = np.zeros(z.size, dtype=np.int64)
    first = np.full(z.size, x.size * y.size, dtype=np.int64)
    layers = max(1, _BLOCK_POINTS // (x.size * y.size))  # whole layers per block when they fit
    for k in range(0, z.size, layers):
        zk = z[k : k + layers]
        for xs in _blocks(x.size, y.size * zk.size):
            valid = _valid_block(x[xs], y, zk, centres, radii)
            flat = valid.reshape(-1, zk.size)  # (x, y) in scan order, by layer
            found = flat.any(axis=0)
            index = xs.start * y.size + np.argmax(flat, axis=0)
            counts[k : k + zk.size] += flat.sum(axis=0)
            first[k : k + zk.size] = np.where(
                found, np.minimum(first[k : k + zk.size], index), first[k : k + zk.size]
            )
    return counts, first


def _valid_layer(
    x: FloatArray, y: FloatArray, z: float, centres: FloatArray, radii: FloatArray
) -> npt.NDArray[np.bool_]:
    """The valid points of the layer at altitude ``z``, shape ``(x.size, y.size)``."""
    layer = np.empty((x.size, y.size), dtype=bool)
    at = np.array([z])
    for xs in _blocks(x.size, y.size):
        layer[xs] = _valid_block(x[xs], y, at, centres, radii)[:, :, 0]
    return layer


def _valid_block(
    x: FloatArray, y: FloatArray, z: FloatArray, centres: FloatArray, radii: FloatArray
) -> npt.NDArray[np.bool_]:
    """Which grid points (x, y, z) are within range of every FAP and not a FAP's position:
    sqrt(dx^2 + dy^2 + dz^2) <= r_i and > 0, summed in that order, in place in one buffer."""
    valid = np.ones((x.size, y.size, z.size), dtype=bool)
    d = np.empty(valid.shape)
    for (cx, cy, cz), r in zip(centres, radii, strict=True):
        dxy = (x - cx)[:, None] ** 2 + (y - cy)[None, :] ** 2
        np.add(dxy[:, :, None], ((z - cz) ** 2)[None, None, :], out=d)
        np.sqrt(d, out=d)
        valid &= d <= r
        valid &= d > 0
    return valid


def _python_round(value: float) -> int:
    return round(value)  # half to even, as the prototype's round()


def _line_choice(coords: FloatArray, centre: float, step: float, offset: float) -> float | None:
    """The grid line through Pc: floor or ceil of Pc, whichever holds more points; equal counts:
    Python's round(Pc) (docs/model.md section 5). Lines sit at ``offset + k step``."""
    index = (centre - offset) / step
    lo, hi = offset + math.floor(index) * step, offset + math.ceil(index) * step
    n_lo = int(np.sum(np.isclose(coords, lo)))
    n_hi = int(np.sum(np.isclose(coords, hi)))
    if n_lo == 0 and n_hi == 0:
        return None
    if n_lo == n_hi:
        return offset + _python_round(index) * step
    return lo if n_lo > n_hi else hi


def _lattice_offset(coords: FloatArray, step: float) -> float:
    """Offset of the lattice from the multiples of ``step`` (0 for the prototype's integer grid)."""
    first = float(coords.min())
    offset = first - step * round(first / step)
    return 0.0 if abs(offset) < 1e-9 else offset


def grid_candidates(
    layer: GridSlice, centre: FloatArray, faps: FloatArray, radii: FloatArray, separation: float
) -> list[LoopCandidate]:
    """T1, T2, T3 on the grid layer (docs/model.md section 5) around ``centre`` (Pc), checked for
    separation.

    T3 runs through the grid lines nearest Pc; with a separation, each of its points is the
    farthest layer point along its line whose segment from that centre keeps clear of the FAPs.
    """
    xs, ys, z = layer.xs, layer.ys, layer.altitude

    def pt(x: float, y: float) -> FloatArray:
        return np.array([x, y, z])

    def row_ends(mask: npt.NDArray[np.bool_]) -> tuple[float, float]:
        return float(xs[mask].min()), float(xs[mask].max())

    def col_ends(mask: npt.NDArray[np.bool_]) -> tuple[float, float]:
        return float(ys[mask].min()), float(ys[mask].max())

    y_lo, y_hi = ys.min(), ys.max()
    x_lo, x_hi = xs.min(), xs.max()
    (a1, b1), (a2, b2) = row_ends(ys == y_lo), row_ends(ys == y_hi)
    (c1, d1), (c2, d2) = col_ends(xs == x_lo), col_ends(xs == x_hi)
    candidates = [
        LoopCandidate(
            "T1", loop_points(centre, pt(a1, y_lo), pt(b1, y_lo), pt(a2, y_hi), pt(b2, y_hi))
        ),
        LoopCandidate(
            "T2", loop_points(centre, pt(x_lo, c1), pt(x_lo, d1), pt(x_hi, c2), pt(x_hi, d2))
        ),
        _grid_t3(layer, centre, faps, radii, separation),
    ]
    return [with_separation(c, faps, separation) for c in candidates]


def _grid_t3(
    layer: GridSlice, pc: FloatArray, faps: FloatArray, radii: FloatArray, separation: float
) -> LoopCandidate:
    xs, ys, z, step = layer.xs, layer.ys, layer.altitude, layer.step
    col = _line_choice(xs, float(pc[0]), step, _lattice_offset(xs, step))
    row = _line_choice(ys, float(pc[1]), step, _lattice_offset(ys, step))
    if col is None or row is None:
        return LoopCandidate(
            "T3", np.repeat(pc[None, :], 7, axis=0), False, "no grid line through Pc"
        )
    cx, cy = col, row
    centre = np.array([cx, cy, z])
    if np.any(np.linalg.norm(faps - centre, axis=1) > radii):
        # A thin layer's rounded centre can fall outside it: no loop can pass there.
        return LoopCandidate(
            "T3",
            np.repeat(centre[None, :], 7, axis=0),
            False,
            "the grid point nearest Pc is out of range of a FAP",
        )
    on_col = np.isclose(xs, cx)
    on_row = np.isclose(ys, cy)
    up = hole_entry(centre, (0.0, 1.0), faps, separation)
    down = hole_entry(centre, (0.0, -1.0), faps, separation)
    left = hole_entry(centre, (-1.0, 0.0), faps, separation)
    right = hole_entry(centre, (1.0, 0.0), faps, separation)
    col_ys = ys[on_col & (ys <= cy + up + 1e-9) & (ys >= cy - down - 1e-9)]
    row_xs = xs[on_row & (xs <= cx + right + 1e-9) & (xs >= cx - left - 1e-9)]
    if col_ys.size == 0 or row_xs.size == 0:
        return LoopCandidate(
            "T3",
            np.repeat(centre[None, :], 7, axis=0),
            False,
            "no grid point on the lines through Pc",
        )
    p1, p4 = np.array([cx, col_ys.max(), z]), np.array([cx, col_ys.min(), z])
    p2, p3 = np.array([row_xs.min(), cy, z]), np.array([row_xs.max(), cy, z])
    return LoopCandidate("T3", loop_points(centre, p1, p2, p3, p4))
