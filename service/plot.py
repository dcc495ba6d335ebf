"""A plan as a picture: a top view and a side view, drawn with matplotlib (SVG or PNG bytes).

Top view (x east, y north): the FAPs with their ids, the feasible slice's exact boundary at the
loop's altitude (``erep_engine.mission.slice_boundary``), the separation discs cut at that
altitude, the candidate loops faint and the flown loop bold with arrows in its direction, Pc, a
scale bar and north. When the slice is small beside the FAPs' spread, an inset magnifies it.
Side view: the east-west vertical plane through Pc, with the altitudes, the FAPs' spheres cut by
that plane, the loop and Pc. The title gives the network, version, loop, transmit power and the
gain (under each energy model when the plan has ``gains_pct``).

matplotlib is the station's (and the study's) dependency, never the engine's: only the OO API is
used (no pyplot, no global state), so drawings in worker threads do not interfere.
"""

from __future__ import annotations

import io
import itertools
import math
import threading
from collections.abc import Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

from erep_engine.mission import slice_boundary
from erep_engine.schema import Plan, Waypoint

__all__ = ["PlotFormat", "gain_text", "render_plan"]

FloatArray = npt.NDArray[np.float64]
PlotFormat = Literal["svg", "png"]

#: Colours: FAPs, the slice, the flown loop, candidates, separation, Pc.
_FAP, _SLICE, _LOOP, _CANDIDATE, _SEPARATION, _PC = (
    "#1f4e9c",
    "#2e9d4f",
    "#d1495b",
    "#7a7a7a",
    "#e08a1e",
    "#222222",
)
#: matplotlib's text layout caches are shared; one drawing at a time keeps them consistent.
_LOCK = threading.Lock()


def gain_text(plan: Plan) -> str:
    """The gain line of the title: the gain as planned, the band of the two rotor laws and the
    article's figure for the same trajectory.

    >>> from erep_engine import plan, example_request
    >>> gain_text(plan({**example_request(), "options": {"energy_model": "article"}}))
    'gain 3.58 % (article model); rotor band -5.33 .. -2.28 %; article 3.58 %'
    """
    g = plan.gains_pct
    low, high = sorted((g.fixed_pitch, g.constant_speed))
    return (
        f"gain {plan.endurance_gain_pct:.2f} % ({plan.energy_model} model); "
        f"rotor band {low:.2f} .. {high:.2f} %; article {g.article:.2f} %"
    )


def _nice_length(span: float) -> float:
    """A 1-2-5 length near a fifth of ``span`` [m], for the scale bar."""
    target = max(span / 5, 1e-3)
    base = 10 ** math.floor(math.log10(target))
    return float(min((b * base for b in (1, 2, 5, 10)), key=lambda v: abs(v - target)))


def _xy(points: Sequence[Waypoint]) -> FloatArray:
    return np.array([[w.x, w.y, w.z] for w in points])


#: Direction arrows along a dense closed curve (a circle's hundreds of chords).
_CURVE_ARROWS = 8


def _draw_loop(ax: Axes, pts: FloatArray, colour: str, width: float, arrows: bool) -> None:
    ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=width, zorder=5, solid_capstyle="round")
    if not arrows:
        return
    segments = [(a, b) for a, b in itertools.pairwise(pts) if np.hypot(*(b[:2] - a[:2])) > 1e-9]
    # a polygon's legs each get an arrow; a dense curve gets _CURVE_ARROWS evenly spaced ones
    step = max(1, len(segments) // _CURVE_ARROWS) if len(segments) > 2 * _CURVE_ARROWS else 1
    for a, b in segments[step // 2 :: step]:
        mid = a[:2] + 0.55 * (b[:2] - a[:2])
        ax.annotate(
            "",
            xy=tuple(mid),
            xytext=tuple(a[:2] + 0.45 * (b[:2] - a[:2])),
            arrowprops={"arrowstyle": "-|>", "color": colour, "lw": width, "mutation_scale": 16},
            zorder=6,
        )


def _top_view(ax: Axes, plan: Plan, ring: FloatArray, zoom: bool = False) -> None:
    """The top view on ``ax``; ``ring``: the plan's ``slice_boundary``."""
    z = plan.altitude_m
    faps = [(f.id, f.position) for f in plan.faps if f.position is not None]
    if len(ring) >= 4:
        ax.add_patch(Polygon(ring, closed=True, fc=_SLICE, ec=_SLICE, alpha=0.22, lw=1.5, zorder=1))
        ax.add_patch(Polygon(ring, closed=True, fill=False, ec=_SLICE, lw=1.6, zorder=2))
    sep = plan.min_separation_m or 0.0
    for _, p in faps:
        dz = p.z - z
        if sep > abs(dz):  # the separation sphere cut at the loop's altitude
            r = math.sqrt(sep * sep - dz * dz)
            ax.add_patch(
                Circle(
                    (p.x, p.y), r, fc="none", ec=_SEPARATION, lw=1.2, ls="--", hatch="///",
                    alpha=0.8, zorder=3,
                )
            )  # fmt: skip
    for c in plan.candidates:
        if c.waypoints and c.kind != plan.trajectory.kind:
            pts = _xy(c.waypoints)
            ax.plot(pts[:, 0], pts[:, 1], color=_CANDIDATE, lw=1.0, ls=":", alpha=0.7, zorder=4)
    flown = _xy(plan.trajectory.waypoints)
    if len(flown) > 1:
        _draw_loop(ax, flown, _LOOP, 2.6, arrows=True)
    pc = plan.gwp_position
    ax.plot(pc.x, pc.y, marker="*", ms=15, color=_PC, mec="white", zorder=8, ls="none")
    if not zoom:
        for fid, p in faps:
            ax.plot(p.x, p.y, marker="^", ms=10, color=_FAP, zorder=7, ls="none")
            ax.annotate(
                fid, (p.x, p.y), xytext=(6, 6), textcoords="offset points", color=_FAP,
                fontsize=10, fontweight="bold", zorder=9,
            )  # fmt: skip
    ax.set_aspect("equal", adjustable="box")


def _extent(points: FloatArray, pad: float) -> tuple[float, float, float, float]:
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = max(float(np.max(hi - lo)), 1.0)
    m = pad * span
    return float(lo[0] - m), float(hi[0] + m), float(lo[1] - m), float(hi[1] + m)


def _decorate_top(ax: Axes, span: float) -> None:
    length = _nice_length(span)
    label = f"{length:g} m" if length >= 1 else f"{length * 100:g} cm"
    ax.add_artist(
        AnchoredSizeBar(
            ax.transData, length, label, "lower right", pad=0.5, sep=4, frameon=True,
            size_vertical=span / 300,
        )
    )  # fmt: skip
    ax.annotate(
        "N", xy=(0.05, 0.95), xytext=(0.05, 0.80), xycoords="axes fraction",
        ha="center", va="center", fontsize=12, fontweight="bold",
        arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.8},
    )  # fmt: skip


def _side_view(ax: Axes, plan: Plan) -> None:
    pc = plan.gwp_position
    faps = [(f, f.position) for f in plan.faps if f.position is not None]
    for f, p in faps:
        dy = p.y - pc.y
        if f.range_m > abs(dy):  # the FAP's sphere cut by the plane y = Pc.y
            r = math.sqrt(f.range_m**2 - dy * dy)
            ax.add_patch(Circle((p.x, p.z), r, fc=_FAP, alpha=0.06, ec=_FAP, lw=1.0, zorder=1))
        ax.plot(p.x, p.z, marker="^", ms=9, color=_FAP, ls="none", zorder=6)
        ax.annotate(f.id, (p.x, p.z), xytext=(5, 5), textcoords="offset points", color=_FAP)
    flown = _xy(plan.trajectory.waypoints)
    ax.axhline(plan.altitude_m, color=_LOOP, lw=1, ls="--", zorder=2)
    ax.plot(flown[:, 0], flown[:, 2], color=_LOOP, lw=2.6, zorder=5)
    ax.plot(pc.x, pc.z, marker="*", ms=14, color=_PC, mec="white", ls="none", zorder=7)
    ax.axhline(0, color="#6b4f2a", lw=2, zorder=2)
    ax.annotate(
        f"loop at z = {plan.altitude_m:.2f} m", (0.02, plan.altitude_m), xycoords=("axes fraction",
        "data"), xytext=(0, -12), textcoords="offset points", color=_LOOP, fontsize=9,
    )  # fmt: skip
    xs = [p.x for _, p in faps] + list(flown[:, 0])
    zs = [p.z for _, p in faps] + [plan.altitude_m]
    reach = max([f.range_m for f, _ in faps] or [1.0])
    ax.set_xlim(min(xs) - 0.6 * reach, max(xs) + 0.6 * reach)
    top = max(zs) + reach
    ax.set_ylim(-0.04 * top, top)  # down to the ground, not the spheres' far side
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("z up [m]")
    ax.set_title(f"side view: section y = {pc.y:.2f} m (east-west through Pc)", fontsize=10)
    ax.grid(alpha=0.3)


def _title(plan: Plan) -> str:
    version = getattr(plan, "version", None)
    name = plan.network_id + (f" v{version}" if version is not None else "")
    loop = (
        "hover at Pc"
        if plan.trajectory.kind == "hover"
        else f"{plan.trajectory.kind} loop {plan.trajectory.length_m:.1f} m"
        f" at {plan.speed_mps:.2f} m/s"
    )
    return f"{name}: {loop}, tx {plan.tx_power_dbm:g} dBm, {gain_text(plan)}"


def render_plan(plan: Plan, fmt: PlotFormat = "svg", *, dpi: int = 110) -> bytes:
    """The plan's picture as SVG or PNG bytes."""
    with _LOCK:
        fig = Figure(figsize=(13, 6.6))
        top, side = fig.subplots(1, 2, width_ratios=[1.25, 1])
        fig.subplots_adjust(left=0.055, right=0.985, top=0.88, bottom=0.15, wspace=0.16)
        ring = slice_boundary(plan)  # the disc intersection: computed once, drawn twice
        _top_view(top, plan, ring)
        faps = np.array([[f.position.x, f.position.y] for f in plan.faps if f.position])
        loop = _xy(plan.trajectory.waypoints)[:, :2]
        everything = np.vstack([a for a in (faps, loop, ring) if len(a)])
        x0, x1, y0, y1 = _extent(everything, 0.12)
        top.set_xlim(x0, x1)
        top.set_ylim(y0, y1)
        span = max(x1 - x0, y1 - y0)
        _decorate_top(top, span)
        detail = np.vstack([a for a in (loop, ring) if len(a)])
        detail_span = float(np.max(detail.max(axis=0) - detail.min(axis=0)))
        if detail_span < 0.2 * span:  # the slice is small: magnify it
            inset = top.inset_axes((0.56, 0.56, 0.42, 0.42))
            _top_view(inset, plan, ring, zoom=True)
            ix0, ix1, iy0, iy1 = _extent(detail, 0.15)
            inset.set_xlim(ix0, ix1)
            inset.set_ylim(iy0, iy1)
            inset.tick_params(labelsize=7)
            inset.set_title("feasible slice, magnified", fontsize=8)
            _decorate_top_scale(inset, max(ix1 - ix0, iy1 - iy0))
            top.indicate_inset_zoom(inset, edgecolor="#444444")
        top.set_xlabel("x east [m]")
        top.set_ylabel("y north [m]")
        top.set_title(f"top view at the loop's altitude z = {plan.altitude_m:.2f} m", fontsize=10)
        top.grid(alpha=0.3)
        _legend(fig, plan)
        _side_view(side, plan)
        fig.suptitle(_title(plan), fontsize=12, fontweight="bold", y=0.975)
        buf = io.BytesIO()
        metadata = {"Date": None} if fmt == "svg" else {}  # reproducible SVG
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
        return buf.getvalue()


def _decorate_top_scale(ax: Axes, span: float) -> None:
    length = _nice_length(span)
    label = f"{length:g} m" if length >= 1 else f"{length * 100:g} cm"
    ax.add_artist(
        AnchoredSizeBar(ax.transData, length, label, "lower right", pad=0.3, sep=2, frameon=False)
    )


def _legend(fig: Figure, plan: Plan) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Line2D([], [], marker="^", color=_FAP, ls="none", ms=9, label="FAP"),
        Patch(fc=_SLICE, alpha=0.3, ec=_SLICE, label="feasible slice"),
        Line2D([], [], color=_LOOP, lw=2.6, label=f"flown loop {plan.trajectory.kind}"),
        Line2D([], [], color=_CANDIDATE, lw=1, ls=":", label="other candidates"),
        Line2D([], [], marker="*", color=_PC, ls="none", ms=12, label="Pc (hover point)"),
    ]
    if plan.min_separation_m:
        label = f"separation {plan.min_separation_m:g} m"
        handles.append(Patch(fc="none", ec=_SEPARATION, hatch="///", ls="--", label=label))
    fig.legend(
        handles=handles, loc="lower center", ncols=len(handles), fontsize=9,
        bbox_to_anchor=(0.5, 0.005),
    )  # fmt: skip
