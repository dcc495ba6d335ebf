"""The grid's block evaluation against a whole-array evaluation written apart (SPEC section 5's
rule: a point is valid within r_i of every FAP and not at a FAP's position).

The blocks (``_BLOCK_POINTS``) keep only each layer's count and first valid point; here they are
made tiny so that every case crosses many block edges, in x and in z.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import erep_engine.grid as grid


def _whole(centres: np.ndarray, radii: np.ndarray, step: float) -> tuple[float, list[float]] | None:
    """Altitude and Pc from one dense boolean array of the lattice (the pre-block algorithm)."""
    reach = step * np.floor(radii / step)
    origin = np.min(centres - reach[:, None], axis=0)
    lo = np.max(centres - radii[:, None], axis=0)
    hi = np.min(centres + radii[:, None], axis=0)
    lo[2] = max(lo[2], 0.0)
    axes = [grid._axis(float(origin[k]), float(lo[k]), float(hi[k]), step) for k in range(3)]
    if any(a.size == 0 for a in axes):
        return None
    x, y, z = np.meshgrid(*axes, indexing="ij")
    valid = np.ones(x.shape, dtype=bool)
    for (cx, cy, cz), r in zip(centres, radii, strict=True):
        d = np.sqrt(((x - cx) ** 2 + (y - cy) ** 2) + (z - cz) ** 2)
        valid &= (d <= r) & (d > 0)
    counts = valid.sum(axis=(0, 1))
    if counts.max() == 0:
        return None
    tied = np.flatnonzero(counts == counts.max())
    keys = [int(np.argmax(valid[:, :, k].reshape(-1))) for k in tied]
    layer = int(tied[int(np.argmin(keys))])
    ix, iy = np.nonzero(valid[:, :, layer])
    return float(axes[2][layer]), [float(axes[0][ix].mean()), float(axes[1][iy].mean())]


@settings(max_examples=150, deadline=None)
@given(
    n=st.integers(1, 6),
    seed=st.integers(0, 2**32 - 1),
    step=st.sampled_from([0.5, 1.0, 1.5, 2.0]),
    block=st.sampled_from([1, 7, 64, 1000]),
    lattice=st.booleans(),
)
def test_blocks_give_the_whole_array_answer(
    n: int, seed: int, step: float, block: int, lattice: bool
) -> None:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-8, 8, (n, 3))
    centres[:, 2] = rng.uniform(0, 4, n)
    radii = rng.uniform(4, 12, n)
    if lattice:  # FAPs on lattice points and integer ranges: boundary points and excluded FAPs
        centres, radii = np.round(centres), np.round(radii)
    expected = _whole(centres, radii, step)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(grid, "_BLOCK_POINTS", block)
        got = grid.grid_slice(centres, radii, step)
    if expected is None:
        assert got is None
        return
    assert got is not None
    assert got.altitude == expected[0]
    assert got.centre[:2].tolist() == pytest.approx(expected[1], abs=1e-12)
