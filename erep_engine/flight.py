"""The EREP loop as flown: its stops, speeds, energy and gain under each energy model.

The article's model (docs/model.md section 4 step 8) flies every leg at V_me and hovers
``turn_hover_s`` at each turn P1..P4. The manoeuvre model (docs/physics.md, section 2) stops
wherever the path changes direction, with no dwell, and flies each rest-to-rest leg at the cruise
speed that maximises the loop's gain. In a steady wind the power is taken at the air-relative
velocity and the baseline is hovering over Pc in that wind, P(|w|) (docs/physics.md, section 5).

References
----------
[1] Rodrigues, Coelho, Ricardo, Campos, "Energy-aware Relay Positioning in Flying Networks"
    (EREP), Algorithm 1; docs/model.md section 4.
[2] W. Dinkelbach, "On nonlinear fractional programming", Management Science 13(7), 492-498,
    1967, doi:10.1287/mnsc.13.7.492.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from erep_engine.defaults import MIN_CRUISE_FRACTION
from erep_engine.manoeuvre import best_cruise_speed, leg_energy, leg_peak_speed, leg_speed_at
from erep_engine.propulsion import hover_power, min_power_speed, propulsion_power
from erep_engine.schema import Rotor, UavParams
from erep_engine.trajectory import TURN_INDICES, loop_energy

__all__ = [
    "FlownLoop",
    "PolygonLegs",
    "air_speed_ground_speed",
    "bearing_deg",
    "crab_headings",
    "fly_polygon_article",
    "fly_polygon_manoeuvre",
    "hover_baseline_power",
    "hovering",
    "min_cruise_speed",
    "polygon_gain",
    "polygon_legs",
    "wind_cruise_speeds",
]

FloatArray = npt.NDArray[np.float64]

#: Smallest turn [rad] that makes a waypoint a stop; straighter joins are flown through.
_STRAIGHT_RAD = 1e-6

#: Heading differences below this [deg] are not reported as a crab.
_CRAB_DEG = 0.1


@dataclass(frozen=True)
class FlownLoop:
    """A loop with its speed profile and energy: ``points`` (k, 3), ground ``speeds`` (k,) and
    ``hover_s`` (k,) at each point, ``headings`` (k,) [deg] (NaN where there is no crab)."""

    points: FloatArray
    speeds: FloatArray
    hover_s: FloatArray
    headings: FloatArray
    length_m: float
    duration_s: float
    energy_j: float
    baseline_w: float  # power of hovering over Pc (P(0), or P(|w|) in wind) [W]
    speed_mps: float  # cruise speed (EREP loop) or mean speed (curve) [m/s]
    leg_speeds: FloatArray | None = None  # cruise ground speed of each rest-to-rest leg [m/s]
    leg_out: FloatArray | None = None  # (k,) plateau speed of the leg leaving each point [m/s]

    @property
    def hover_j(self) -> float:
        """Energy of hovering at Pc for the loop's duration [J]."""
        return self.duration_s * self.baseline_w

    @property
    def gain(self) -> float:
        """Endurance gain over hovering, E_hover / E_loop - 1 (0 for an empty loop)."""
        return self.hover_j / self.energy_j - 1 if self.energy_j > 0 else 0.0

    @property
    def mean_power_w(self) -> float:
        return self.energy_j / self.duration_s if self.duration_s > 0 else self.baseline_w


def min_cruise_speed(uav: UavParams) -> float:
    """The slowest cruise [m/s] of a loop flown stop to stop: ``MIN_CRUISE_FRACTION`` of V_me.

    A loop that does not pay has its best cruise tending to 0 (its mean power tends to the hover
    power from above): a hover by another name, whose loss is never shown. Its cruise is held at
    this floor instead, and the plan reports the loss at a speed that is a flight
    (docs/physics.md, section 2).

    >>> round(min_cruise_speed(UavParams()), 4)
    1.0212
    """
    return MIN_CRUISE_FRACTION * min_power_speed(uav)


def hover_baseline_power(uav: UavParams, wind: FloatArray) -> float:
    """Power [W] of holding a ground point: flight at airspeed |w| (docs/physics.md, section 5).

    >>> round(hover_baseline_power(UavParams(), np.array([3.0, 0, 0])), 2)
    157.55
    """
    speed = float(np.hypot(wind[0], wind[1]))
    return hover_power(uav) if speed == 0 else float(propulsion_power(speed, uav))


def hovering(point: FloatArray, uav: UavParams, wind: FloatArray) -> FlownLoop:
    """The GWP baseline as a plan: hover at ``point``, gain 0."""
    heading = bearing_deg(-wind) if np.any(wind[:2] != 0) else math.nan
    return FlownLoop(
        point[None, :].astype(float),
        np.zeros(1),
        np.zeros(1),
        np.array([heading]),
        0.0,
        0.0,
        0.0,
        hover_baseline_power(uav, wind),
        0.0,
    )


def bearing_deg(vector: FloatArray) -> float:
    """Compass bearing [deg] of a horizontal vector (x east, y north), clockwise from north.

    >>> bearing_deg(np.array([1.0, 0, 0])), bearing_deg(np.array([0.0, -1, 0]))
    (90.0, 180.0)
    """
    return float(np.degrees(np.arctan2(vector[0], vector[1])) % 360.0)


@dataclass(frozen=True)
class PolygonLegs:
    """A closed polyline cut into rest-to-rest legs at every change of direction.

    ``lengths`` (n,) and unit ``directions`` (n, 3) of the legs; per point of the polyline:
    whether it is a ``stop``, the leg it lies on (``leg``) and its distance along it (``offset``).
    """

    lengths: FloatArray
    directions: FloatArray
    stop: npt.NDArray[np.bool_]
    leg: npt.NDArray[np.intp]
    offset: FloatArray


def polygon_legs(points: FloatArray) -> PolygonLegs:
    """The rest-to-rest legs of the closed polyline ``points`` (k, 3), first point = last.

    Zero-length segments are dropped and straight joins flown through: T3's Pc lies on two
    straight legs (P2 -> P3 and P4 -> P1), so its loop has four legs.

    >>> c, p1, p2 = np.zeros(3), np.array([0.0, 5, 0]), np.array([-3.0, 0, 0])
    >>> p3, p4 = np.array([4.0, 0, 0]), np.array([0.0, -2, 0])
    >>> legs = polygon_legs(np.stack([c, p1, p2, c, p3, p4, c]))
    >>> np.round(legs.lengths, 3).tolist(), legs.stop.tolist()
    ([5.831, 7.0, 4.472, 7.0], [False, True, True, False, True, True, False])
    """
    seg = np.diff(points, axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = np.flatnonzero(length > 1e-9 * (1 + float(np.max(length, initial=0.0))))
    k = points.shape[0]
    if keep.size == 0:
        return PolygonLegs(
            np.zeros(0), np.zeros((0, 3)), np.ones(k, bool), np.zeros(k, np.intp), np.zeros(k)
        )
    unit = seg[keep] / length[keep, None]
    previous = np.roll(unit, 1, axis=0)
    turns = np.sum(unit * previous, axis=1) < math.cos(_STRAIGHT_RAD)  # at each kept start
    if not np.any(turns):
        turns[0] = True
    first = int(np.flatnonzero(turns)[0])
    order = np.roll(np.arange(keep.size), -first)  # kept segments from the first stop on
    leg_of_seg = np.cumsum(turns[order]) - 1
    n = int(leg_of_seg[-1]) + 1
    lengths = np.bincount(leg_of_seg, weights=length[keep[order]], minlength=n).astype(float)
    directions = np.zeros((n, 3))
    directions[leg_of_seg] = unit[order]
    start_offset = np.zeros(keep.size)
    for j in range(1, keep.size):  # a few segments: distance of each start along its leg
        if leg_of_seg[j] == leg_of_seg[j - 1]:
            start_offset[j] = start_offset[j - 1] + length[keep[order[j - 1]]]
    # Each point takes the kept segment starting there, or the next one (a point repeating the
    # next one, P1 = P2, shares its stop; the closing point is the first point again).
    seg_pos = np.empty(keep.size, np.intp)
    seg_pos[order] = np.arange(keep.size)
    nxt = np.searchsorted(keep, np.arange(k))
    nxt[nxt == keep.size] = 0
    stop = turns[nxt]
    pos = seg_pos[nxt]
    return PolygonLegs(lengths, directions, stop, leg_of_seg[pos], start_offset[pos])


def air_speed_ground_speed(airspeed: float, directions: FloatArray, wind: FloatArray) -> FloatArray:
    """Ground speed [m/s] along unit ``directions`` (n, 3) when flying at ``airspeed`` in
    ``wind``: V_g = w_par + sqrt(V_a^2 - w_perp^2) (docs/physics.md, section 5).

    >>> air_speed_ground_speed(10.0, np.array([[1.0, 0, 0], [0.0, 1, 0]]), np.array([3.0, 0, 0]))
    array([13.        ,  9.53939201])
    """
    w_par = directions @ wind
    w_perp2 = np.maximum(float(wind @ wind) - w_par * w_par, 0.0)
    ground: FloatArray = w_par + np.sqrt(np.maximum(airspeed * airspeed - w_perp2, 0.0))
    return ground


def crab_headings(velocity: FloatArray, wind: FloatArray, track: FloatArray) -> FloatArray:
    """Bearing [deg] of the air-relative velocity at each point where it differs from the track
    (NaN elsewhere and in still air)."""
    out = np.full(velocity.shape[0], np.nan)
    if not np.any(wind[:2] != 0):
        return out
    air = velocity - wind
    head = np.degrees(np.arctan2(air[:, 0], air[:, 1])) % 360.0
    trk = np.degrees(np.arctan2(track[:, 0], track[:, 1])) % 360.0
    differ = np.abs((head - trk + 180.0) % 360.0 - 180.0) > _CRAB_DEG
    out[differ] = head[differ]
    return out


def fly_polygon_article(
    points: FloatArray, uav: UavParams, turn_hover_s: float, wind: FloatArray
) -> FlownLoop:
    """The EREP loop as the article flies it: V_me on every leg, ``turn_hover_s`` at P1..P4 [1].

    In wind, each segment is flown at airspeed V_me (ground speed ``air_speed_ground_speed``) and
    the hovers are flight at airspeed |w|. In still air the energy is step 8 of docs/model.md
    section 4 exactly.
    """
    v_me = min_power_speed(uav)
    p_me = propulsion_power(v_me, uav)
    seg = np.diff(points, axis=0)
    length = np.linalg.norm(seg, axis=1)
    total = float(np.sum(length))
    unit = seg / np.where(length > 0, length, 1.0)[:, None]
    hover = np.zeros(points.shape[0])
    hover[list(TURN_INDICES)] = turn_hover_s
    if not np.any(wind != 0):
        energy = loop_energy(total, v_me, p_me, hover_power(uav), turn_hover_s)
        duration, joules = energy.duration_s, energy.erep_j
        ground = np.full(seg.shape[0], v_me)
    else:
        ground = air_speed_ground_speed(v_me, unit, wind)
        flying = float(np.sum(length / ground))
        turning = 4 * turn_hover_s
        duration = flying + turning
        joules = flying * p_me + turning * hover_baseline_power(uav, wind)
    outgoing = np.append(ground, ground[0])  # speed leaving each point (the last closes)
    speeds = np.where(hover > 0, 0.0, outgoing)
    track = np.vstack([unit, unit[:1]])
    velocity = speeds[:, None] * track
    return FlownLoop(
        points,
        speeds,
        hover,
        crab_headings(velocity, wind, track),
        total,
        duration,
        joules,
        hover_baseline_power(uav, wind),
        v_me,
        leg_out=outgoing,
    )


def wind_cruise_speeds(
    legs: PolygonLegs,
    uav: UavParams,
    rotor: Rotor,
    wind: FloatArray,
    grid: int = 48,
    min_speed: float = 0.0,
) -> FloatArray:
    """Per-leg cruise ground speeds [m/s] minimising a stopping loop's mean power in ``wind``:
    Dinkelbach's iteration [2] (lambda <- mean power; each leg minimises E_i - lambda T_i).

    Each leg's speed is searched on a grid from ``min_speed`` (or the leg's cap, if lower) up to
    its triangle-profile cap sqrt(a_max L) and the largest ground speed keeping the airspeed
    within ``uav.max_speed_mps``, then refined by a parabola through the best grid point and its
    neighbours.
    """
    a = uav.max_accel_mps2
    u = legs.directions
    v_top = air_speed_ground_speed(uav.max_speed_mps, u, wind)
    cap = np.minimum(np.sqrt(a * legs.lengths), np.maximum(v_top, 1e-3))  # (n,)
    low = np.minimum(min_speed, cap)
    frac = np.linspace(0.0 if min_speed > 0 else 1.0 / grid, 1.0, grid)[:, None]
    speeds = low + frac * (cap - low)  # (g, n)
    energy, time = leg_energy(legs.lengths, speeds, a, uav, rotor, u, wind)
    lam = float(np.sum(energy[-1]) / np.sum(time[-1]))
    cols = np.arange(u.shape[0])
    for _ in range(20):
        best = np.argmin(energy - lam * time, axis=0)
        new = float(np.sum(energy[best, cols]) / np.sum(time[best, cols]))
        if abs(new - lam) <= 1e-12 * lam:
            break
        lam = new
    f = energy - lam * time
    inner = np.clip(best, 1, grid - 2)
    f0, f1, f2 = f[inner - 1, cols], f[inner, cols], f[inner + 1, cols]
    denom = f0 - 2 * f1 + f2
    shift = np.where(denom > 0, 0.5 * (f0 - f2) / np.where(denom > 0, denom, 1.0), 0.0)
    shift = np.where(best == inner, np.clip(shift, -1.0, 1.0), 0.0)
    step = frac[1, 0] - frac[0, 0]
    result: FloatArray = low + (frac[inner, 0] + shift * step) * (cap - low)
    return result


def polygon_gain(
    legs: PolygonLegs, uav: UavParams, rotor: Rotor, wind: FloatArray, cruise: FloatArray | float
) -> float:
    """Gain over hovering [-] of the rest-to-rest ``legs`` flown at ``cruise`` (one, or one per
    leg): ``fly_polygon_manoeuvre``'s gain without its speed profile, e.g. under the other rotor
    law (0 for a loop of no length)."""
    if legs.lengths.size == 0:
        return 0.0
    per_leg = np.broadcast_to(np.asarray(cruise, float), legs.lengths.shape)
    a = uav.max_accel_mps2
    energy, time = leg_energy(legs.lengths, per_leg, a, uav, rotor, legs.directions, wind)
    return float(hover_baseline_power(uav, wind) * np.sum(time) / np.sum(energy) - 1)


def fly_polygon_manoeuvre(
    points: FloatArray,
    uav: UavParams,
    rotor: Rotor,
    wind: FloatArray,
    cruise: FloatArray | float | None = None,
    legs: PolygonLegs | None = None,
) -> FlownLoop:
    """The loop flown rest to rest between its corners (docs/physics.md, section 2).

    ``cruise`` None: in still air the single cruise speed that maximises the gain (a bounded
    1-D search), in wind each leg's ground speed from ``wind_cruise_speeds``, both at least
    ``min_cruise_speed`` (a leg too short to reach it peaks at sqrt(a_max L)); otherwise the
    given cruise speed (one, or one per leg). ``legs``: ``polygon_legs(points)``, if known.
    """
    legs = polygon_legs(points) if legs is None else legs
    a = uav.max_accel_mps2
    baseline = hover_baseline_power(uav, wind)
    if legs.lengths.size == 0:
        return hovering(points[0], uav, wind)
    if cruise is None:
        floor = min_cruise_speed(uav)
        if np.any(wind != 0):
            cruise = wind_cruise_speeds(legs, uav, rotor, wind, min_speed=floor)
        else:
            cruise = best_cruise_speed(
                legs.lengths, a, uav, rotor, uav.max_speed_mps, min_speed=floor
            )
    per_leg = np.broadcast_to(np.asarray(cruise, float), legs.lengths.shape)
    energy, time = leg_energy(legs.lengths, per_leg, a, uav, rotor, legs.directions, wind)
    peaks = leg_peak_speed(legs.lengths, per_leg, a)
    along = leg_speed_at(legs.offset, legs.lengths[legs.leg], per_leg[legs.leg], a)
    speeds = np.where(legs.stop, 0.0, along)
    track = legs.directions[legs.leg]
    return FlownLoop(
        points,
        speeds,
        np.zeros(points.shape[0]),
        crab_headings(speeds[:, None] * track, wind, track),
        float(np.sum(legs.lengths)),
        float(np.sum(time)),
        float(np.sum(energy)),
        baseline,
        float(np.max(peaks)),
        per_leg.copy(),
        peaks[legs.leg],
    )
