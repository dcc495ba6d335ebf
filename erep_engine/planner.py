"""EREP end to end (the article's Algorithm 1): from a ``PlanRequest`` to a ``Plan``.

Composes the physics (``radio``, ``propulsion``), the geometry (``region`` or ``grid``), the
separation rules (``separation``) and the loops (``trajectory``); it re-implements none of them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from pydantic import ValidationError

from erep_engine.checks import non_finite_fields
from erep_engine.curves import (
    Stadium,
    largest_circle,
    longest_stadium,
    polyline_inside,
    stadium_samples,
)
from erep_engine.defaults import BASELINE_HOVER_MINUTES
from erep_engine.errors import (
    ErepError,
    InfeasibleError,
    NonFinitePlanError,
    invalid_request,
)
from erep_engine.flight import (
    FlownLoop,
    fly_polygon_article,
    fly_polygon_manoeuvre,
    hover_baseline_power,
    hovering,
    polygon_gain,
    polygon_legs,
)
from erep_engine.geo import enu_to_geodetic
from erep_engine.grid import grid_candidates, grid_slice
from erep_engine.propulsion import hover_power, max_range_speed, min_power_speed, propulsion_power
from erep_engine.radio import LinkTarget, fspl_range, select_targets
from erep_engine.region import (
    discs_at,
    largest_slice_altitude,
    minimax_scale,
    slice_geometry,
)
from erep_engine.schema import (
    Candidate,
    EnduranceMinutes,
    EnergyPerLoop,
    FapLink,
    FixedTxPower,
    GainsPct,
    GeoPosition,
    LoopFamily,
    MaxEnduranceTxPower,
    Plan,
    PlanOptions,
    PlanPosition,
    PlanRequest,
    PowerWatts,
    Trajectory,
    TrajectoryKind,
    Waypoint,
)
from erep_engine.separation import nearest_clear_point
from erep_engine.speed_profile import circle_speed, fly_curve, price_curve
from erep_engine.trajectory import (
    LoopCandidate,
    best_candidate,
    exact_candidates,
)

__all__ = ["plan", "validate_request"]

FloatArray = npt.NDArray[np.float64]

#: Slack on the power comparisons [dB]: a power meeting the need to this precision is feasible.
_DB_TOL = 1e-9


def validate_request(request: PlanRequest | Mapping[str, Any]) -> PlanRequest:
    """The request as a ``PlanRequest``; malformed input raises ``InvalidRequestError``."""
    if isinstance(request, PlanRequest):
        return request
    try:
        return PlanRequest.model_validate(request)
    except ValidationError as exc:
        raise invalid_request(exc) from exc


@dataclass
class _Layout:
    """Where the relay goes at one transmit power: the slice, Pc and the candidate loops."""

    altitude: float
    pc: FloatArray
    area: float
    candidates: list[LoopCandidate]
    warnings: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class _Option:
    """One loop the relay could fly, priced under the applied model."""

    family: LoopFamily
    kind: TrajectoryKind
    flown: FlownLoop | None  # None: the loop cannot be flown
    gains: GainsPct | None
    reason: str | None = None


@dataclass
class _Decision:
    """What to fly at one transmit power: every option, the chosen one, and why."""

    options: list[_Option]
    chosen: _Option
    warnings: list[str]


def _power_steps(options: PlanOptions, needed_dbm: float) -> Iterator[float]:
    """The transmit powers to try, in order (docs/model.md section 4 step 2)."""
    tx = options.tx_power
    if isinstance(tx, FixedTxPower):
        if needed_dbm <= tx.dbm + _DB_TOL:
            yield tx.dbm
        return
    # min_feasible and max_endurance climb the same ladder; the first stops at the first plan.
    first = (
        0
        if needed_dbm <= tx.start_dbm
        else math.ceil((needed_dbm - tx.start_dbm) / tx.step_db - _DB_TOL)
    )
    k = first
    while tx.start_dbm + k * tx.step_db <= tx.max_dbm + _DB_TOL:
        yield tx.start_dbm + k * tx.step_db
        k += 1


def _layout_exact(
    centres: FloatArray, radii: FloatArray, inner: FloatArray, separation: float
) -> _Layout | str:
    z = largest_slice_altitude(centres, radii, inside_z=float(inner[2]))
    discs = discs_at(z, centres, radii)
    geometry = slice_geometry(discs) if discs is not None else None
    if geometry is None or geometry.area <= 0:
        # A single-point volume (the spheres just touch): Pc is that point.
        point = np.array(inner, dtype=float)
        return _finish(centres, radii, point, separation, lambda pc: (0.0, []))
    pc = np.array([geometry.cx, geometry.cy, z])

    def build(c: FloatArray) -> tuple[float, list[LoopCandidate]]:
        """The slice through c (the largest one, unless Pc had to leave it) and its loops."""
        at, shape = (discs, geometry) if c[2] == z else (discs_at(c[2], centres, radii), None)
        shape = shape or (slice_geometry(at) if at is not None else None)
        if at is None or shape is None or shape.area <= 0:
            return 0.0, []
        return shape.area, exact_candidates(at, c, centres, separation, shape)

    return _finish(centres, radii, pc, separation, build)


def _layout_grid(
    centres: FloatArray, radii: FloatArray, step: float, separation: float
) -> _Layout | str:
    layer = grid_slice(centres, radii, step)
    if layer is None:
        return f"no point of the {step:g} m grid is within range of every FAP"

    def build(c: FloatArray) -> tuple[float, list[LoopCandidate]]:
        """The layer's loops; none (a hover) when Pc had to leave the layer."""
        if c[2] != layer.altitude:
            return layer.area, []
        return layer.area, grid_candidates(layer, c, centres, radii, separation)

    return _finish(centres, radii, layer.centre, separation, build, in_layer_first=True)


def _finish(
    centres: FloatArray,
    radii: FloatArray,
    pc: FloatArray,
    separation: float,
    build: Callable[[FloatArray], tuple[float, list[LoopCandidate]]],
    *,
    in_layer_first: bool = False,
) -> _Layout | str:
    """Clear Pc of the FAPs and build the slice's candidates around it (docs/geometry.md).

    The hover point is the point of the feasible volume nearest Pc that keeps min_separation_m
    from every FAP; ``in_layer_first`` (grid) looks in Pc's layer first.
    """
    cleared = None
    if in_layer_first:
        cleared = nearest_clear_point(pc, centres, radii, separation, in_plane=True)
    if cleared is None:
        cleared = nearest_clear_point(pc, centres, radii, separation)
    if cleared is None:
        return (
            f"the centre ({pc[0]:.3f}, {pc[1]:.3f}, {pc[2]:.3f}) of the largest slice is within "
            f"min_separation_m {separation:g} m of a FAP, and no point of the feasible volume "
            f"keeps min_separation_m from every FAP"
        )
    warnings = []
    if not np.array_equal(cleared, pc):
        warnings.append(
            f"Pc moved from ({pc[0]:.3f}, {pc[1]:.3f}, {pc[2]:.3f}) to ({cleared[0]:.3f}, "
            f"{cleared[1]:.3f}, {cleared[2]:.3f}), {np.linalg.norm(cleared - pc):.3f} m, the "
            f"nearest point keeping min_separation_m {separation:g} m from every FAP"
        )
    area, candidates = build(cleared)
    if cleared[2] != pc[2]:
        warnings.append(
            f"no point of the slice at {pc[2]:.3f} m keeps min_separation_m {separation:g} m "
            f"from every FAP as near as one at {cleared[2]:.3f} m: "
            + (
                "the relay hovers there, off the grid layer"
                if in_layer_first
                else "the loops are built on the slice at that altitude"
            )
        )
    return _Layout(float(cleared[2]), cleared, area, candidates, warnings)


def _infeasible(
    ids: list[str],
    centres: FloatArray,
    unit_ranges: FloatArray,
    options: PlanOptions,
    needed_dbm: float,
    reasons: list[tuple[float, str]],
) -> InfeasibleError:
    tx = options.tx_power
    top = tx.dbm if isinstance(tx, FixedTxPower) else tx.max_dbm
    radii = unit_ranges * 10 ** (top / 20)
    n = len(ids)
    i, j = np.triu_indices(n, k=1)
    gap = np.linalg.norm(centres[i] - centres[j], axis=1) - radii[i] - radii[j]
    order = np.argsort(-gap)
    pairs = [
        f"FAPs {ids[i[k]]!r} and {ids[j[k]]!r} are "
        f"{gap[k] + radii[i[k]] + radii[j[k]]:.1f} m apart, "
        f"{gap[k]:.1f} m more than their ranges {radii[i[k]]:.1f} m + {radii[j[k]]:.1f} m"
        for k in order[:3]
        if gap[k] > 0
    ]
    where = "the fixed" if isinstance(tx, FixedTxPower) else "the maximum"
    if needed_dbm > top + _DB_TOL:
        why = "; ".join(pairs) if pairs else "the spheres meet pairwise but have no common point"
        message = (
            f"no point is within range of every FAP at {where} transmit power {top:g} dBm: {why}; "
            f"a common point needs at least {needed_dbm:.2f} dBm"
        )
    else:
        first, _ = reasons[0]
        tried = f"{first:g} dBm" if len(reasons) == 1 else f"each of {first:g} to {top:g} dBm"
        message = f"no relay position at {tried}: {reasons[-1][1]}"
    return InfeasibleError(message)


def _wind(options: PlanOptions) -> FloatArray:
    return np.zeros(3) if options.wind is None else np.array(options.wind.vector)


def _polygon_option(candidate: LoopCandidate, options: PlanOptions) -> _Option:
    """An EREP candidate loop flown under the applied model, with its gains under each model."""
    uav, wind = options.uav, _wind(options)
    if not candidate.valid:
        return _Option("erep", candidate.kind, None, None, candidate.reason)
    article = fly_polygon_article(candidate.points, uav, options.turn_hover_s, wind)
    legs = polygon_legs(candidate.points)
    cruise: FloatArray | float
    if options.energy_model == "article":
        flown, cruise = article, min_power_speed(uav)
    else:
        flown = fly_polygon_manoeuvre(candidate.points, uav, uav.rotor, wind, legs=legs)
        cruise = 0.0 if flown.leg_speeds is None else flown.leg_speeds
    gains: dict[str, float] = {"article": 100 * article.gain}
    for rotor in ("constant_speed", "fixed_pitch"):
        if options.energy_model == "manoeuvre" and rotor == uav.rotor:
            gains[rotor] = 100 * flown.gain
        else:
            gains[rotor] = 100 * polygon_gain(legs, uav, rotor, wind, cruise)
    return _Option("erep", candidate.kind, flown, GainsPct(**gains))


#: Stadium radii tried, as fractions of the largest circle's.
_STADIUM_FRACTIONS = (0.75, 0.5)


def _stadium_score(shape: Stadium, options: PlanOptions) -> float:
    """A quick estimate of a stadium's mean power [W] to rank shapes: its arcs at the circle's
    best speed, its straights at the mean of that speed and the peak the straight allows."""
    uav = options.uav
    a_max = uav.max_accel_mps2
    v_arc, p_arc = circle_speed(shape.b, uav, uav.rotor, a_max)
    v_me = min_power_speed(uav)
    peak = min(v_me, math.sqrt(v_arc * v_arc + a_max * shape.straight_m))
    v_line = 0.5 * (v_arc + peak)
    t_arc, t_line = 2 * math.pi * shape.b / v_arc, 2 * shape.straight_m / v_line
    p_line = float(propulsion_power(v_line, uav))
    return (t_arc * p_arc + t_line * p_line) / (t_arc + t_line)


def _continuous_options(
    layout: _Layout, centres: FloatArray, radii: FloatArray, options: PlanOptions
) -> list[_Option]:
    """The largest inscribed circle, and the best-looking stadium if the volume is elongated,
    flown with their best speed profiles (docs/physics.md, sections 3-4)."""
    wind, sep = _wind(options), options.min_separation_m
    circle = largest_circle(centres, radii, sep, layout.pc)
    if circle is None or circle.length_m < options.min_loop_length_m:
        size = 0.0 if circle is None else circle.length_m
        return [
            _Option(
                "continuous",
                "circle",
                None,
                None,
                f"the largest circle in the feasible volume is {size:.3f} m long, less than "
                f"min_loop_length_m {options.min_loop_length_m:g} m",
            )
        ]
    shapes: list[Stadium] = [circle]
    stadiums = [
        st
        for f in _STADIUM_FRACTIONS
        if (st := longest_stadium(centres, radii, sep, circle.z, f * circle.b)) is not None
        and st.straight_m > 0.25 * st.b
        and st.length_m >= options.min_loop_length_m
    ]
    if stadiums:
        score, best = min(
            ((_stadium_score(st, options), st) for st in stadiums), key=lambda pair: pair[0]
        )
        if score < _stadium_score(circle, options):
            shapes.append(best)
    return [_curve_option(shape, centres, radii, options, wind) for shape in shapes]


def _curve_option(
    shape: Stadium,
    centres: FloatArray,
    radii: FloatArray,
    options: PlanOptions,
    wind: FloatArray,
) -> _Option:
    uav = options.uav
    samples = stadium_samples(shape)
    kind: TrajectoryKind = "circle" if shape.kind == "circle" else "stadium"
    if not polyline_inside(samples.points, centres, radii, options.min_separation_m):
        return _Option(
            "continuous", kind, None, None, "its polyline leaves the feasible volume (rounding)"
        )
    flown = fly_curve(samples, uav, uav.rotor, wind, uav.max_accel_mps2)
    gains: dict[str, float] = {}
    baseline = flown.baseline_w
    e_art, t_art = price_curve(samples, flown.speeds, uav, uav.rotor, wind, article=True)
    gains["article"] = 100 * (baseline * t_art / e_art - 1)
    for rotor in ("constant_speed", "fixed_pitch"):
        if rotor == uav.rotor:
            gains[rotor] = 100 * flown.gain
        else:
            e, t = price_curve(samples, flown.speeds, uav, rotor, wind)
            gains[rotor] = 100 * (baseline * t / e - 1)
    if options.energy_model == "article":
        flown = dataclasses.replace(flown, energy_j=e_art, duration_s=t_art)
    return _Option("continuous", kind, flown, GainsPct(**gains))


_ZERO_GAINS = GainsPct(article=0.0, constant_speed=0.0, fixed_pitch=0.0)


def _decide(
    layout: _Layout, centres: FloatArray, radii: FloatArray, options: PlanOptions
) -> _Decision:
    """Price the candidate loops and choose one (options.loop; docs/physics.md).

    Under the article's model ``auto`` chooses between the EREP loop and hovering: that model
    cannot price a curve's turning (it would credit any curve with the ceiling P(0)/P(V_me) - 1).
    """
    hover = _Option("hover", "hover", hovering(layout.pc, options.uav, _wind(options)), _ZERO_GAINS)
    erep = [_polygon_option(c, options) for c in layout.candidates]
    curves: list[_Option] = []
    if options.loop == "continuous" or (
        options.loop == "auto" and options.energy_model == "manoeuvre"
    ):
        curves = _continuous_options(layout, centres, radii, options)
    every = [*erep, *curves, hover]
    warnings: list[str] = []
    longest = best_candidate(layout.candidates)
    too_small = longest is None or longest.length_m < options.min_loop_length_m
    length = 0.0 if longest is None else longest.length_m
    if options.loop == "hover":
        return _Decision(every, hover, warnings)
    if options.loop == "continuous":
        flown_curves = [o for o in curves if o.flown is not None]
        if not flown_curves:
            warnings.append(f"no continuous loop fits: {curves[0].reason}; the relay hovers at Pc")
            return _Decision(every, hover, warnings)
        return _Decision(every, max(flown_curves, key=_option_gain), warnings)
    if options.loop == "erep":
        if too_small:
            warnings.append(
                f"the feasible slice is too small for a loop (longest valid loop {length:.3f} m, "
                f"min_loop_length_m {options.min_loop_length_m:g} m): the relay hovers at Pc, "
                "gain 0 %"
            )
            return _Decision(every, hover, warnings)
        assert longest is not None
        chosen = next(o for o, c in zip(erep, layout.candidates, strict=True) if c is longest)
        return _Decision(every, chosen, warnings)
    # auto: the highest gain under the applied model among the loops that can be flown
    flyable = [
        o
        for o, c in zip(erep, layout.candidates, strict=True)
        if o.flown is not None and c.length_m >= options.min_loop_length_m
    ] + [o for o in curves if o.flown is not None]
    if not flyable:
        warnings.append(
            f"the feasible slice is too small for a loop (longest valid loop {length:.3f} m, "
            f"min_loop_length_m {options.min_loop_length_m:g} m): the relay hovers at Pc, gain 0 %"
        )
        return _Decision(every, hover, warnings)
    best = max(flyable, key=_option_gain)
    assert best.flown is not None
    gain_pct = 100 * best.flown.gain
    if gain_pct < options.min_gain_pct:
        flown = best.flown
        what = f"the best loop ({best.kind}, {flown.length_m:.1f} m at {flown.speed_mps:.2f} m/s)"
        if gain_pct <= 0:
            verdict = f"would lose {-gain_pct:.2f} % of endurance against hovering"
        else:
            verdict = (
                f"would gain only {gain_pct:.2f} %, below options.min_gain_pct "
                f"{options.min_gain_pct:g} %"
            )
        warnings.append(f"hovering at Pc: {what} {verdict} under the {options.energy_model} model")
        return _Decision(every, hover, warnings)
    return _Decision(every, best, warnings)


def _option_gain(option: _Option) -> float:
    return -math.inf if option.flown is None else option.flown.gain


def plan(request: PlanRequest | Mapping[str, Any]) -> Plan:
    """Plan the relay of one network: EREP, the article's Algorithm 1 (docs/model.md section 4).

    The README's example: a 6.5 m loop that the article credits with 3.6 %, and that loses
    1.8 % against hovering once its four stops are paid for (docs/physics.md). The largest
    circle that fits, 4.4 m, gains 0.1 % at 0.5 m/s: less than ``min_gain_pct`` (0.5 %), so the
    default plan hovers at Pc and says why:

    >>> from erep_engine.schema import example_request
    >>> example = example_request()
    >>> p = plan({**example, "options": {"energy_model": "article", "loop": "erep"}})
    >>> p.trajectory.kind, p.tx_power_dbm, round(p.endurance_gain_pct, 1)
    ('T3', 7.0, 3.6)
    >>> honest = plan(example)
    >>> honest.loop, honest.trajectory.kind, round(honest.endurance_gain_pct, 1)
    ('hover', 'hover', 0.0)
    >>> honest.candidates[2].kind, round(honest.candidates[2].gains_pct.fixed_pitch, 1)
    ('T3', -1.8)
    >>> round(honest.candidates[3].gains_pct.fixed_pitch, 1)  # the circle
    0.1
    """
    req = validate_request(request)
    try:
        # Extreme numbers the schema lets through (a UAV of 1e300 N) overflow somewhere: that
        # is the request's fault, answered as one error naming the plan's non-finite fields.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            result = _plan(req)
    except ErepError:
        raise
    except (ArithmeticError, ValueError) as exc:
        raise NonFinitePlanError(
            f"the plan overflowed ({type(exc).__name__}: {str(exc)[:100]}): the request's "
            "numbers are too large or too small for the model (battery_wh, powers, UAV)"
        ) from exc
    bad = non_finite_fields(result.model_dump())
    if bad:
        names = [".".join(str(part) for part in loc) for loc in bad]
        raise NonFinitePlanError(
            f"the plan's {', '.join(names[:5])} would not be finite: the request's numbers are "
            "too large or too small for the model (battery_wh, powers, UAV parameters)",
            errors=[
                {
                    "loc": ["plan", *loc],
                    "msg": "the result is not a finite number",
                    "type": "finite",
                }
                for loc in bad[:20]
            ],
        )
    return result


def _plan(req: PlanRequest) -> Plan:
    """Algorithm 1 on a validated request (``plan`` checks what it gives)."""
    options = req.options
    radio = options.radio
    ids = [f.id for f in req.faps]
    centres = req.fap_positions()
    targets = select_targets(
        ids,
        [f.demand_mbps for f in req.faps],
        radio.mcs_table,
        options.snr_margin_db,
        cap=options.demand_policy == "cap",
    )
    snr = np.array([t.target_snr_db for t in targets])
    unit_ranges = fspl_range(0.0, snr, radio.noise_dbm, radio.frequency_hz)  # at 0 dBm
    scale, inner = minimax_scale(centres, unit_ranges)
    needed_dbm = 20 * math.log10(scale) if scale > 0 else -math.inf

    best: tuple[float, FloatArray, _Layout, _Decision] | None = None
    first_dbm: float | None = None
    reasons: list[tuple[float, str]] = []  # (power tried, why it gave no plan)
    for tx_dbm in _power_steps(options, needed_dbm):
        radii = unit_ranges * 10 ** (tx_dbm / 20)
        if options.geometry == "exact":
            found = _layout_exact(centres, radii, inner, options.min_separation_m)
        else:
            found = _layout_grid(centres, radii, options.grid_step_m, options.min_separation_m)
        if not isinstance(found, _Layout):
            reasons.append((tx_dbm, found))
            continue
        first_dbm = tx_dbm if first_dbm is None else first_dbm
        decision = _decide(found, centres, radii, options)
        if best is None or _gain(decision) > _gain(best[3]) + 1e-12:
            best = (tx_dbm, radii, found, decision)
        if not isinstance(options.tx_power, MaxEnduranceTxPower):
            break
    if best is None:
        raise _infeasible(ids, centres, unit_ranges, options, needed_dbm, reasons)
    tx_dbm, radii, layout, decision = best
    if isinstance(options.tx_power, FixedTxPower):
        first_dbm = None
    return _assemble(req, centres, targets, tx_dbm, radii, layout, decision, first_dbm)


def _gain(decision: _Decision) -> float:
    flown = decision.chosen.flown
    return 0.0 if flown is None else flown.gain


def _waypoints(flown: FlownLoop, origin: GeoPosition | None) -> list[Waypoint]:
    """The flown loop's points with their speeds, hovers, crab headings and WGS84 positions."""
    return [
        Waypoint(
            x=float(p[0]),
            y=float(p[1]),
            z=float(p[2]),
            hover_s=float(h),
            speed_mps=float(v),
            leg_speed_mps=None if math.isnan(leg) else float(leg),
            heading_deg=None if math.isnan(head) else float(head),
            geo=g,
        )
        for p, h, v, leg, head, g in zip(
            flown.points,
            flown.hover_s,
            flown.speeds,
            np.full(len(flown.points), np.nan) if flown.leg_out is None else flown.leg_out,
            flown.headings,
            _geo(flown.points, origin),
            strict=True,
        )
    ]


def _candidate(option: _Option, origin: GeoPosition | None) -> Candidate:
    flown = option.flown
    return Candidate(
        loop=option.family,
        kind=option.kind,
        length_m=0.0 if flown is None else flown.length_m,
        speed_mps=0.0 if flown is None else flown.speed_mps,
        gains_pct=option.gains,
        valid=flown is not None,
        reason=option.reason,
        waypoints=[] if flown is None else _waypoints(flown, origin),
    )


def _geo(points: FloatArray, origin: GeoPosition | None) -> list[GeoPosition | None]:
    """The WGS84 positions of local points (k, 3) [m]; all None without an origin."""
    if origin is None:
        return [None] * len(points)
    lat, lon, alt = enu_to_geodetic(
        points[:, 0], points[:, 1], points[:, 2], origin.lat_deg, origin.lon_deg, origin.alt_m
    )
    return [
        GeoPosition(lat_deg=float(a), lon_deg=float(o), alt_m=float(h))
        for a, o, h in zip(lat, lon, alt, strict=True)
    ]


def _placed(points: FloatArray, origin: GeoPosition | None) -> list[PlanPosition]:
    return [
        PlanPosition(x=float(p[0]), y=float(p[1]), z=float(p[2]), geo=g)
        for p, g in zip(points, _geo(points, origin), strict=True)
    ]


def _assemble(
    req: PlanRequest,
    centres: FloatArray,
    targets: list[LinkTarget],
    tx_dbm: float,
    radii: FloatArray,
    layout: _Layout,
    decision: _Decision,
    min_feasible_dbm: float | None,
) -> Plan:
    options = req.options
    uav = options.uav
    article = options.energy_model == "article"
    chosen = decision.chosen
    flown = chosen.flown
    assert flown is not None and chosen.gains is not None
    speed = min_power_speed(uav) if article else flown.speed_mps
    p_hover = hover_baseline_power(uav, _wind(options))
    warnings = [
        f"demand of FAP {fap.id!r} capped from {fap.demand_mbps:g} to {t.demand_mbps:g} Mbit/s "
        "(demand_policy 'cap')"
        for fap, t in zip(req.faps, targets, strict=True)
        if t.capped
    ]
    warnings += layout.warnings
    warnings += [f"{c.kind} discarded: {c.reason}" for c in layout.candidates if not c.valid]
    warnings += decision.warnings
    pc = layout.pc
    battery_j = (
        options.battery_wh * 3600
        if options.battery_wh
        else hover_power(uav) * BASELINE_HOVER_MINUTES * 60
    )
    origin = options.origin
    fap_positions = _placed(centres, origin)
    return Plan(
        network_id=req.network_id,
        geometry=options.geometry,
        tx_power_dbm=tx_dbm,
        faps=[
            FapLink(
                id=fap.id,
                demand_mbps=t.demand_mbps,
                mcs=t.mcs,
                target_snr_db=t.target_snr_db,
                range_m=float(r),
                fair_share_mbps=t.fair_share_mbps,
                position=where,
            )
            for fap, t, r, where in zip(req.faps, targets, radii, fap_positions, strict=True)
        ],
        altitude_m=layout.altitude,
        gwp_position=_placed(pc[None, :], origin)[0],
        slice_area_m2=layout.area,
        trajectory=Trajectory(
            kind=chosen.kind,
            waypoints=_waypoints(flown, origin),
            length_m=flown.length_m,
            loop_duration_s=flown.duration_s,
        ),
        energy_model=options.energy_model,
        loop=chosen.family,
        gains_pct=chosen.gains,
        min_feasible_tx_power_dbm=min_feasible_dbm,
        speed_mps=speed,
        uav=uav,
        turn_hover_s=options.turn_hover_s,
        max_range_speed_mps=max_range_speed(uav),
        power_w=PowerWatts(
            hover=p_hover, cruise=propulsion_power(speed, uav), mean=flown.mean_power_w
        ),
        energy_per_loop_j=EnergyPerLoop(erep=flown.energy_j, hover_baseline=flown.hover_j),
        endurance_gain_pct=100 * flown.gain,
        battery_wh=battery_j / 3600,
        endurance_min=EnduranceMinutes(
            erep=battery_j / flown.mean_power_w / 60, hover_baseline=battery_j / p_hover / 60
        ),
        candidates=[_candidate(o, origin) for o in decision.options],
        warnings=warnings,
        origin=origin,
        min_separation_m=options.min_separation_m,
        wind=options.wind,
    )
