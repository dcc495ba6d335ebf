"""Flight twin of one relay UAV: flies a plan's path as a point mass, in fixed time steps.

Pure and deterministic: no clock, no I/O. ``FlightSim.advance(dt)`` moves simulated time on by
``dt`` seconds. The twin shares nothing of the planner's arithmetic but the power law: it reads the
plan's path (the waypoints), the waypoints' target speeds, the UAV and its acceleration bound, and
flies them itself, its power at every step coming from its own velocity and acceleration through
``erep_engine.manoeuvre.flight_power`` (the thrust-ratio extension of Zeng et al. 2019, eq. 12,
docs/physics.md section 1), at the air-relative velocity v_ground - wind. It never reads the
plan's predicted energy, duration, gain or leg profiles.

How a manoeuvre plan is flown (``_kinematic``): a point mass moves along the polyline of the
waypoints, its arc length ``s`` and speed ``v`` stepped every ``step_s`` (0.02 s by default) with a
constant tangential acceleration per step (exact kinematics within the step, the step cut only to
land exactly on a stop or a lap's end). Its total acceleration, tangential plus centripetal
v^2 * curvature (the curvature of the polyline at its vertices, the circle through each vertex and
its two neighbours, linear in between), stays within ``uav.max_accel_mps2``:

- stops: a waypoint with ``speed_mps`` 0, and in an EREP loop (T1, T2, T3) every change of
  direction. The UAV brakes into each stop on the braking envelope v^2 = 2 a_max d (it never
  overshoots) and accelerates out of it at a_max;
- target speeds: each waypoint's ``speed_mps``, linear in arc length between two moving
  waypoints; next to a stop, the moving neighbour's speed. A straight leg from stop to stop flies
  at the ``leg_speed_mps`` of the stop it leaves (its cruise: in wind every leg has its own);
  for a plan without it, at its interior waypoints' speed where they lie on its plateau (below
  the accelerating and braking ramps), otherwise at the plan's cruise ``speed_mps``;
- a look-ahead envelope (a backward pass over the path, two laps round a closed loop) lowers the
  target wherever braking must start early for a slower point ahead or a tight curve
  (v^2 |curvature| <= a_max).

Power per step is taken at the step's mid-point (the mid-point rule: second order in ``step_s``).
Since a loop's flight is periodic once it leaves a stop (or settles on a closed curve), one lap is
simulated when a plan arrives and then replayed lap after lap; a newer plan mid-flight is reached
by a simulated transit (brake along the current heading, then a straight rest-to-rest leg).

An ``article``-model plan is flown as the article describes it (SPEC section 4): constant
airspeed ``speed_mps`` (V_me) on every leg, instantaneous turns, and ``hover_s`` hovered at each
turn. ``hover`` mode (the GWP baseline) holds the plan's ``gwp_position``, which in wind is flight
at airspeed |w| (docs/physics.md, section 5).

States (``phase``):

- ``waiting``: no plan yet; the UAV is on the ground, simulated time does not run;
- ``loop``: flying the plan's loop (``erep`` mode), over and over;
- ``hover``: hovering at the plan's ``gwp_position`` (``hover`` mode, or a plan that hovers);
- ``transit``: a newer plan arrived in flight; flying to the new loop's start (or hover point);
- ``depleted``: the battery is empty; the UAV has landed and uses no more energy.

The first plan starts the flight at the loop's start, at rest on its first stop (an EREP loop,
counted in laps from there) or at speed on its first waypoint (a closed curve), or at the hover
point: two UAVs in the two modes started by the same plan compare over the same simulated time.

>>> sim = FlightSim("hover", battery_j=None)
>>> sim.phase
'waiting'
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from erep_engine.manoeuvre import flight_power, thrust_ratio
from erep_engine.propulsion import min_power_speed
from erep_engine.schema import Plan, Position, Rotor, UavParams, Wind
from service.contract import AgentMode, FlightPhase, StoredPlan, Telemetry

__all__ = [
    "DEFAULT_STEP_S",
    "EREP_LOOP_KINDS",
    "FlightSim",
    "Phase",
    "Track",
    "Vec3",
    "article_track",
    "kinematic_track",
    "wind_vector",
]

Phase = FlightPhase
Vec3 = tuple[float, float, float]
FloatArray = npt.NDArray[np.float64]

#: Time step of the kinematic simulation [s] of simulated time.
DEFAULT_STEP_S = 0.02

#: Trajectory kinds flown as polygons whose every change of direction is a stop.
EREP_LOOP_KINDS = frozenset({"T1", "T2", "T3"})

#: Segments shorter than this [m] are merged away; times below it [s] are no time.
_EPS = 1e-9
#: A vertex turning by more than this [rad] in an EREP loop is a stop.
_TURN_RAD = 1e-6
#: Relative slack of "on the braking envelope".
_ENVELOPE_TOL = 1e-6


def wind_vector(wind: Wind | None) -> FloatArray:
    """The air's velocity (east, north, up) [m/s] of a wind (zeros in still air)."""
    return np.zeros(3) if wind is None else np.array(wind.vector, dtype=float)


@dataclass(frozen=True)
class Track:
    """A flight sampled at its step boundaries: times ``t`` (k + 1,) [s], positions ``pos`` and
    ground velocities ``vel`` (k + 1, 3); per step the acceleration ``accel`` (k, 3) [m/s^2],
    thrust ratio ``kappa`` (k,) and power ``power`` (k,) [W]; ``energy`` (k + 1,) [J] is the
    running sum (power constant within a step). ``forever``: a hover that lasts until told.
    ``steady``: every step is flown at the constant velocity ``vel`` of its start (the
    article's legs and hovers) rather than at one changing linearly within it."""

    t: FloatArray
    pos: FloatArray
    vel: FloatArray
    accel: FloatArray
    kappa: FloatArray
    power: FloatArray
    energy: FloatArray
    forever: bool = False
    steady: bool = False

    @property
    def duration_s(self) -> float:
        return math.inf if self.forever else float(self.t[-1])

    @property
    def energy_j(self) -> float:
        return math.inf if self.forever else float(self.energy[-1])

    @property
    def mean_power_w(self) -> float:
        if self.forever or self.t[-1] <= 0:
            return float(self.power[0])
        return float(self.energy[-1] / self.t[-1])

    def _step(self, tau: float) -> int:
        if self.forever:
            return 0
        j = int(np.searchsorted(self.t, tau, side="right")) - 1
        return min(max(j, 0), self.power.size - 1)

    def energy_at(self, tau: float) -> float:
        """Energy [J] used from the start of the track to ``tau`` [s] into it."""
        j = self._step(tau)
        return float(self.energy[j] + self.power[j] * (tau - self.t[j]))

    def time_at_energy(self, joules: float) -> float:
        """The time [s] into the track at which it has used ``joules`` [J]."""
        if self.forever:
            return joules / float(self.power[0])
        j = int(np.searchsorted(self.energy, joules, side="left")) - 1
        j = min(max(j, 0), self.power.size - 1)
        if self.power[j] <= 0:
            return float(self.t[j])
        return float(self.t[j] + (joules - self.energy[j]) / self.power[j])

    def state_at(self, tau: float) -> tuple[FloatArray, FloatArray, int]:
        """Position and velocity at ``tau`` (linear within a step) and the step's index."""
        j = self._step(tau)
        if self.forever:
            return self.pos[0], self.vel[0], 0
        h = self.t[j + 1] - self.t[j]
        f = 0.0 if h <= 0 else min(max((tau - self.t[j]) / h, 0.0), 1.0)
        pos = self.pos[j] + f * (self.pos[j + 1] - self.pos[j])
        if self.steady:
            return pos, self.vel[j], j
        vel = self.vel[j] + f * (self.vel[j + 1] - self.vel[j])
        return pos, vel, j


def hover_track(at: FloatArray, uav: UavParams, rotor: Rotor, wind: FloatArray) -> Track:
    """Holding ground point ``at``: flight at airspeed |w| (P(0) in still air), forever."""
    power = flight_power(-wind, np.zeros(3), uav, rotor).reshape(1)
    zero = np.zeros((1, 3))
    return Track(
        np.zeros(2), np.vstack([at, at]), np.zeros((2, 3)), zero, np.ones(1), power,
        np.zeros(2), forever=True,
    )  # fmt: skip


def _finish(
    t: FloatArray,
    pos: FloatArray,
    vel: FloatArray,
    v_mid: FloatArray,
    accel: FloatArray,
    uav: UavParams,
    rotor: Rotor,
    wind: FloatArray,
) -> Track:
    """A Track from step boundaries and each step's mid-point velocity and acceleration."""
    power = flight_power(v_mid - wind, accel, uav, rotor)
    h = np.diff(t)
    energy = np.concatenate([[0.0], np.cumsum(power * h)])
    return Track(t, pos, vel, accel, thrust_ratio(accel), power, energy)


# -- the path ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Path:
    """A polyline to fly: vertices ``points`` (n + 1, 3) at arc lengths ``s``; per segment the
    unit direction and the target speed at its two ends; per vertex whether it is a stop, the
    signed horizontal curvature [1/m] and the look-ahead speed envelope [m/s]; per segment the
    braking rate the envelope assumed."""

    points: FloatArray
    s: list[float]
    unit: FloatArray
    cap0: list[float]
    cap1: list[float]
    stop: list[bool]
    curvature: list[float]
    envelope: list[float]
    brake: list[float]
    closed: bool

    @property
    def length(self) -> float:
        return self.s[-1]

    def segment(self, s: float) -> int:
        """Index of the segment holding arc length ``s`` (the one ahead at a vertex)."""
        i = bisect.bisect_right(self.s, s) - 1
        return min(max(i, 0), len(self.cap0) - 1)

    def target(self, s: float) -> float:
        """The speed to fly at ``s`` [m/s]: the target speed, lowered by the envelope."""
        i = self.segment(s)
        s0, s1 = self.s[i], self.s[i + 1]
        f = min(max((s - s0) / (s1 - s0), 0.0), 1.0)
        cap = self.cap0[i] + f * (self.cap1[i] - self.cap0[i])
        ahead = self.envelope[i + 1] ** 2 + 2 * self.brake[i] * max(s1 - s, 0.0)
        return min(cap, math.sqrt(ahead))

    def curvature_at(self, s: float) -> float:
        i = self.segment(s)
        s0, s1 = self.s[i], self.s[i + 1]
        f = min(max((s - s0) / (s1 - s0), 0.0), 1.0)
        return self.curvature[i] + f * (self.curvature[i + 1] - self.curvature[i])


def _menger_curvature(prev: FloatArray, here: FloatArray, nxt: FloatArray) -> FloatArray:
    """Signed curvature [1/m] of the circle through three horizontal points (positive: left)."""
    d1, d2, c = here - prev, nxt - here, nxt - prev
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    norm = np.linalg.norm(d1[:, :2], axis=1) * np.linalg.norm(d2[:, :2], axis=1)
    norm *= np.linalg.norm(c[:, :2], axis=1)
    kappa: FloatArray = np.where(norm > 0, 2 * cross / np.where(norm > 0, norm, 1.0), 0.0)
    return kappa


def _make_path(
    points: FloatArray,
    speeds: FloatArray,
    stops: npt.NDArray[np.bool_],
    cruise: float,
    a_max: float,
    closed: bool,
    polygon: bool,
    legs: FloatArray | None = None,
) -> _Path:
    """The path of ``points`` (n + 1, 3) (closed: the last equals the first) with the target
    ``speeds`` and ``stops`` of its vertices, and ``legs``, the cruise speed of the leg leaving
    each vertex (NaN: not given)."""
    seg = np.diff(points, axis=0)
    length = np.linalg.norm(seg, axis=1)
    unit = seg / length[:, None]
    s = np.concatenate([[0.0], np.cumsum(length)])
    n = length.size
    if polygon or not closed:
        curvature = np.zeros(n + 1)
    else:
        ring = points[:-1]
        k = _menger_curvature(np.roll(ring, 1, axis=0), ring, np.roll(ring, -1, axis=0))
        curvature = np.append(k, k[0])
    cap0, cap1 = np.empty(n), np.empty(n)
    for i in range(n):
        a, b = speeds[i], speeds[i + 1]
        cap0[i], cap1[i] = (b if stops[i] else a), (a if stops[i + 1] else b)
    if polygon:
        # a straight leg from stop to stop: its plateau speed where a waypoint shows it
        stop_at = np.flatnonzero(stops)
        for first, last in itertools.pairwise(stop_at):
            leg = s[last] - s[first]
            if legs is not None and math.isfinite(legs[first]):
                v = float(legs[first])  # the plan says it
            else:
                inner = range(first + 1, last)
                shown = [
                    speeds[j]
                    for j in inner
                    if speeds[j]
                    < math.sqrt(2 * a_max * min(s[j] - s[first], s[last] - s[j])) * (1 - 1e-6)
                ]
                v = max(shown) if shown else cruise
            v = min(v, math.sqrt(a_max * leg))
            cap0[first:last] = v
            cap1[first:last] = v
    else:
        both = np.asarray(stops[:-1]) & np.asarray(stops[1:])
        cap0[both] = cap1[both] = cruise
    # the look-ahead envelope: vertex limits, then a backward pass (twice round a closed loop)
    limit = np.minimum(np.append(cap0, cap1[-1]), np.insert(cap1, 0, cap0[0]))
    if closed:
        limit[0] = limit[-1] = min(cap0[0], cap1[-1])
    bend = np.abs(curvature)
    lateral = np.where(bend > 0, np.sqrt(a_max * (1 - 1e-6) / np.maximum(bend, 1e-300)), np.inf)
    limit = np.minimum(limit, lateral)
    # stops are not in it: the integrator brakes into them exactly on v^2 = 2 a_max d
    envelope = limit.copy()
    brake = np.full(n, a_max)
    for _ in range(2 if closed else 1):
        for i in range(n - 1, -1, -1):
            bent = max(bend[i], bend[i + 1])
            guess = min(limit[i], math.sqrt(envelope[i + 1] ** 2 + 2 * a_max * length[i]))
            rate = math.sqrt(max(a_max**2 - (guess**2 * bent) ** 2, 0.05 * a_max**2))
            brake[i] = rate
            envelope[i] = min(limit[i], math.sqrt(envelope[i + 1] ** 2 + 2 * rate * length[i]))
        if closed:
            envelope[-1] = envelope[0]
    return _Path(
        points, s.tolist(), unit, cap0.tolist(), cap1.tolist(), [bool(x) for x in stops],
        curvature.tolist(), envelope.tolist(), brake.tolist(), closed,
    )  # fmt: skip


def _integrate(
    path: _Path, v_start: float, step_s: float, a_max: float
) -> tuple[list[float], list[float], list[float], list[float]]:
    """Fly ``path`` once from its start at speed ``v_start``: per step its duration, start arc
    length, start speed and tangential acceleration."""
    hs: list[float] = []
    ss: list[float] = []
    vs: list[float] = []
    acc: list[float] = []

    def record(h: float, s: float, v: float, a: float) -> None:
        hs.append(h)
        ss.append(s)
        vs.append(v)
        acc.append(a)

    stops = [i for i, stop in enumerate(path.stop) if stop]
    end = path.length
    s, v = 0.0, v_start
    previous = 0.0  # the last step's tangential acceleration
    nxt = bisect.bisect_right(stops, 0)  # index in ``stops`` of the next stop ahead
    limit = 10_000_000
    while end - s > _EPS * (1 + end):
        if len(hs) > limit:
            raise RuntimeError(f"the flight of a {end:.1f} m path does not end; stuck at {s} m")
        h = step_s
        stop_s = path.s[stops[nxt]] if nxt < len(stops) else math.inf
        distance = stop_s - s
        bend = abs(path.curvature_at(s))
        free = math.sqrt(max(a_max * a_max - (v * v * bend) ** 2, 0.0))
        desired = path.target(s + v * h)
        a = min(max((desired - v) / h, -free), free)
        if 0 < a < free * (1 - 1e-9) and previous >= free * (1 - 1e-9):
            h = min(h, (desired - v) / free)  # event: the ramp reaches its target in this step
            a = free
        if math.isfinite(distance):
            need = v * v / (2 * distance) if distance > 0 else math.inf
            if need >= a_max * (1 - _ENVELOPE_TOL):  # on the braking envelope: land on the stop
                a = -need
                if v <= -a * h:  # the stop is reached within this step
                    h = v / need if need > 0 else 0.0
                    record(h, s, v, a)
                    s, v, previous = stop_s, 0.0, 0.0
                    nxt += 1
                    continue
            else:  # the largest acceleration still able to stop there after this step
                disc = a_max * (a_max * h * h - 4 * v * h + 8 * distance)
                a_stop = (-(2 * v + a_max * h) + math.sqrt(max(disc, 0.0))) / (2 * h)
                if a_stop < a:  # event: this step meets the braking envelope; cut it there
                    c = (2 * a_max * distance - v * v) / (a + a_max)
                    root = math.sqrt(max(v * v + a * c, 0.0))
                    tau = c / (2 * v) if abs(a) < 1e-12 else (root - v) / a
                    if 0 < tau < h:
                        h = tau
                    else:
                        a = max(a_stop, -a_max)
        ds = v * h + 0.5 * a * h * h
        if s + ds >= end:  # the lap ends within this step (a closed curve, no stop there)
            rest = end - s
            root = math.sqrt(max(v * v + 2 * a * rest, 0.0))
            h = rest / v if abs(a) < 1e-12 else (root - v) / a
            ds = rest
        record(h, s, v, a)
        previous = a
        s = s + ds if s + ds < end else end
        v = max(v + a * h, 0.0)
        if s >= stop_s - _EPS * (1 + end):  # on a stop by rounding: it is reached
            s, v, previous = stop_s, 0.0, 0.0
            nxt += 1
    return hs, ss, vs, acc


def _track_of(
    path: _Path,
    flight: tuple[list[float], list[float], list[float], list[float]],
    uav: UavParams,
    rotor: Rotor,
    wind: FloatArray,
) -> Track:
    """The Track of an integrated flight: positions, velocities, accelerations and powers."""
    h, s0, v0, a = (np.asarray(x, dtype=float) for x in flight)
    last = 0.0 if path.stop[-1] else max(v0[-1] + a[-1] * h[-1], 0.0)
    v_end = np.append(v0[1:], last)
    s_knots = np.asarray(path.s)
    t = np.concatenate([[0.0], np.cumsum(h)])

    def place(s: FloatArray) -> tuple[FloatArray, npt.NDArray[np.intp]]:
        i = np.clip(np.searchsorted(s_knots, s, side="right") - 1, 0, path.unit.shape[0] - 1)
        return path.points[i] + (s - s_knots[i])[:, None] * path.unit[i], i

    pos, seg_b = place(np.append(s0, path.length))
    seg_b[-1] = seg_b[-2]  # the end: still on the last sample's segment
    vel = np.append(v0, v_end[-1])[:, None] * path.unit[seg_b]
    s_mid = s0 + 0.5 * v0 * h + 0.125 * a * h * h
    v_mid = v0 + 0.5 * a * h
    _, seg_m = place(s_mid)
    u = path.unit[seg_m]
    k = np.asarray(path.curvature)
    f = np.clip((s_mid - s_knots[seg_m]) / (s_knots[seg_m + 1] - s_knots[seg_m]), 0.0, 1.0)
    curvature = k[seg_m] + f * (k[seg_m + 1] - k[seg_m])
    horizontal = np.linalg.norm(u[:, :2], axis=1)
    normal = np.column_stack([-u[:, 1], u[:, 0], np.zeros(u.shape[0])])
    normal /= np.where(horizontal > 0, horizontal, 1.0)[:, None]
    accel = a[:, None] * u + (v_mid * v_mid * curvature)[:, None] * normal
    return _finish(t, pos, vel, v_mid[:, None] * u, accel, uav, rotor, wind)


def kinematic_track(
    points: FloatArray,
    speeds: FloatArray,
    stops: npt.NDArray[np.bool_],
    cruise: float,
    uav: UavParams,
    rotor: Rotor,
    wind: FloatArray,
    *,
    closed: bool,
    polygon: bool,
    v_start: float | None = None,
    step_s: float = DEFAULT_STEP_S,
    legs: FloatArray | None = None,
) -> Track:
    """One flight along ``points`` (n + 1, 3), time-stepped (see the module docstring).

    ``v_start`` None on a closed path: the speed the lap settles at (the lap is flown again
    from its own end speed until they agree), so that the returned lap can be replayed.
    ``legs``: the cruise speed of the leg leaving each vertex (NaN where not given).
    """
    a_max = uav.max_accel_mps2
    path = _make_path(points, speeds, stops, cruise, a_max, closed, polygon, legs)
    settle = v_start is None
    v = path.envelope[0] if v_start is None else v_start
    flight = _integrate(path, v, step_s, a_max)
    for _ in range(4 if settle else 0):
        h, _, vs, acc = flight
        v_end = vs[-1] + acc[-1] * h[-1]
        if abs(v_end - v) <= 1e-9 * (1 + v):
            break
        v = v_end
        flight = _integrate(path, v, step_s, a_max)
    return _track_of(path, flight, uav, rotor, wind)


def _ring(plan: Plan) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The loop's distinct consecutive vertices (the closing repeat and zero-length segments
    dropped), their target speeds, hovers and the cruise speeds of the legs leaving them (NaN
    where the plan gives none)."""
    wps = plan.trajectory.waypoints
    pts = np.array([[w.x, w.y, w.z] for w in wps], dtype=float)
    spd = np.array([w.speed_mps for w in wps], dtype=float)
    hov = np.array([w.hover_s for w in wps], dtype=float)
    leg = np.array([math.nan if w.leg_speed_mps is None else w.leg_speed_mps for w in wps])
    keep: list[int] = []
    for i in range(pts.shape[0]):
        if keep and np.linalg.norm(pts[i] - pts[keep[-1]]) <= _EPS * (1 + plan.trajectory.length_m):
            hov[keep[-1]] += hov[i]
            spd[keep[-1]] = min(spd[keep[-1]], spd[i])
            leg[keep[-1]] = leg[i]  # the merged point leaves along the later one's leg
            continue
        keep.append(i)
    if len(keep) > 1 and np.linalg.norm(pts[keep[-1]] - pts[keep[0]]) <= _EPS * (
        1 + plan.trajectory.length_m
    ):
        last = keep.pop()
        hov[keep[0]] += hov[last]
        spd[keep[0]] = min(spd[keep[0]], spd[last])
    return pts[keep], spd[keep], hov[keep], leg[keep]


def loop_track(
    plan: Plan, wind: FloatArray, step_s: float = DEFAULT_STEP_S, from_rest: bool = False
) -> Track | None:
    """One lap of a manoeuvre plan's loop, flown by the twin; None for a loop of no length.

    An EREP loop starts (and ends) at rest on its first stop; a closed curve on its first
    waypoint, at the speed it settles at (``from_rest``: at rest there, a spin-up lap).
    """
    pts, spd, _, legs = _ring(plan)
    if pts.shape[0] < 2:
        return None
    polygon = plan.trajectory.kind in EREP_LOOP_KINDS
    n = pts.shape[0]
    incoming = pts - np.roll(pts, 1, axis=0)
    outgoing = np.roll(pts, -1, axis=0) - pts
    cos_turn = np.sum(incoming * outgoing, axis=1) / (
        np.linalg.norm(incoming, axis=1) * np.linalg.norm(outgoing, axis=1)
    )
    stops = spd <= 0
    if polygon:
        stops |= cos_turn < math.cos(_TURN_RAD)
    start = int(np.flatnonzero(stops)[0]) if np.any(stops) else 0
    order = np.append(np.roll(np.arange(n), -start), start)
    cruise = plan.speed_mps if plan.speed_mps > 0 else float(np.max(spd))
    if cruise <= 0:
        return None
    v_start = 0.0 if (stops[start] or from_rest) else None
    return kinematic_track(
        pts[order], spd[order], stops[order], cruise, plan.uav, plan.uav.rotor, wind,
        closed=True, polygon=polygon, v_start=v_start, step_s=step_s, legs=legs[order],
    )  # fmt: skip


def article_track(plan: Plan, wind: FloatArray) -> Track | None:
    """One loop of an ``article``-model plan as the article flies it (SPEC section 4): every
    leg at constant airspeed ``plan.speed_mps`` (V_me; in wind, crabbing, at the ground speed
    that gives it), instantaneous turns, ``hover_s`` hovered on arriving at each waypoint."""
    pts, _, hov, _ = _ring(plan)
    if pts.shape[0] < 2 or plan.speed_mps <= 0:
        return None
    uav, rotor = plan.uav, plan.uav.rotor
    times, starts, vels = [0.0], [pts[0]], []
    n = pts.shape[0]
    for i in range(n):
        here, there = pts[i], pts[(i + 1) % n]
        if hov[i] > 0:
            vels.append(np.zeros(3))
            times.append(times[-1] + hov[i])
            starts.append(here)
        seg = there - here
        length = float(np.linalg.norm(seg))
        u = seg / length
        w_par = float(u @ wind)
        w_perp2 = max(float(wind @ wind) - w_par * w_par, 0.0)
        ground = w_par + math.sqrt(max(plan.speed_mps**2 - w_perp2, 0.0))
        if ground <= 0:
            raise ValueError(
                f"an airspeed of {plan.speed_mps:.2f} m/s cannot make way against this wind"
            )
        vels.append(ground * u)
        times.append(times[-1] + length / ground)
        starts.append(there)
    t = np.asarray(times)
    v = np.asarray(vels)
    pos = np.asarray(starts)
    vel = np.vstack([v, v[:1]])
    accel = np.zeros_like(v)
    track = _finish(t, pos, vel, v, accel, uav, rotor, wind)
    return dataclasses.replace(track, steady=True)


def _transit_track(
    here: FloatArray,
    velocity: FloatArray,
    target: FloatArray,
    cruise: float,
    uav: UavParams,
    wind: FloatArray,
    step_s: float,
) -> Track | None:
    """From ``here`` at ``velocity`` to rest at ``target``: brake along the heading at a_max,
    then a straight rest-to-rest leg at most ``cruise`` fast."""
    a_max = uav.max_accel_mps2
    speed = float(np.linalg.norm(velocity))
    points = [here]
    if speed > 1e-9:
        points.append(here + velocity / speed * (speed * speed / (2 * a_max)) * (1 + 1e-9))
    if np.linalg.norm(target - points[-1]) > 1e-6:
        points.append(target)
    if len(points) < 2:
        return None
    pts = np.asarray(points)
    stops = np.ones(len(points), dtype=bool)
    spd = np.full(len(points), cruise)
    spd[1:] = 0.0
    return kinematic_track(
        pts, spd, stops, cruise, uav, uav.rotor, wind, closed=False, polygon=True,
        v_start=speed if speed > 1e-9 else 0.0, step_s=step_s,
    )  # fmt: skip


def _vec(p: Position) -> FloatArray:
    return np.array([p.x, p.y, p.z], dtype=float)


class FlightSim:
    """The state of one simulated UAV; see the module docstring for the phases."""

    def __init__(
        self,
        mode: AgentMode,
        battery_j: float | None = None,
        *,
        wind: Wind | None = None,
        step_s: float = DEFAULT_STEP_S,
    ) -> None:
        """``battery_j``: battery energy [J]; None takes the plan's ``battery_wh`` at take-off.
        ``wind``: the wind flown in; None takes the plan's (still air when it gives none).
        ``step_s``: the time step of the kinematic simulation [s]."""
        if not step_s > 0 or not math.isfinite(step_s):
            raise ValueError(f"step_s = {step_s} s must be a finite number > 0")
        self.mode: AgentMode = mode
        self.plan: StoredPlan | None = None
        self.phase: Phase = "waiting"
        self.sim_time_s = 0.0
        self.energy_used_j = 0.0
        self.loops_completed = 0
        self.step_s = step_s
        self.wind_override = wind
        self.wind = wind_vector(wind)
        self.position: Vec3 = (0.0, 0.0, 0.0)
        self.last_loop_energy_j: float | None = None
        self.last_loop_s: float | None = None
        self._battery_j = battery_j
        self._queue: list[Track] = []  # what is still to fly before the steady program
        self._transit: Track | None = None
        self._program: Track | None = None  # the steady lap (replayed) or the hover
        self._track: Track | None = None
        self._tau = 0.0
        self._lap_energy0 = 0.0
        self._lap_time0 = 0.0

    # -- plans --------------------------------------------------------------------------------

    def accepts(self, plan: StoredPlan) -> bool:
        """True when ``plan`` is newer than the one flown (same network, higher version)."""
        if self.plan is None:
            return True
        return plan.network_id == self.plan.network_id and plan.version > self.plan.version

    def _plan_wind(self, plan: Plan) -> FloatArray:
        if self.wind_override is not None:
            return wind_vector(self.wind_override)
        return wind_vector(plan.wind)

    def apply(self, plan: StoredPlan) -> bool:
        """Take a plan; returns False (and changes nothing) for an older or repeated version."""
        if not self.accepts(plan):
            return False
        first = self.plan is None
        here, velocity = self._state()
        wind = self._plan_wind(plan)
        # Every track of the plan is computed before anything changes, with floating-point
        # errors raised: a plan whose flight overflows is refused whole (FloatingPointError is
        # an ArithmeticError), and the plan flown so far stays as it was.
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            lap: Track | None = None
            if self.mode == "erep":
                if plan.energy_model == "article":
                    lap = article_track(plan, wind)
                else:
                    lap = loop_track(plan, wind, self.step_s)
            hover = hover_track(_vec(plan.gwp_position), plan.uav, plan.uav.rotor, wind)
            program = lap if lap is not None else hover
            queue: list[Track] = []
            transit: Track | None = None
            if not first and self.phase != "depleted":
                cruise = plan.speed_mps if plan.speed_mps > 0 else min_power_speed(plan.uav)
                transit = _transit_track(
                    here, velocity, program.pos[0], cruise, plan.uav, wind, self.step_s
                )
                if transit is not None:
                    queue.append(transit)
                moving = lap is not None and float(np.linalg.norm(lap.vel[0])) > 0
                if transit is not None and moving and plan.energy_model != "article":
                    spin_up = loop_track(plan, wind, self.step_s, from_rest=True)
                    if spin_up is not None:
                        queue.append(spin_up)
        for track in (program, hover, *queue):
            if not (np.all(np.isfinite(track.energy)) and np.all(np.isfinite(track.pos))):
                raise ValueError("the plan's flight has no finite energy or position")
        self.plan = plan
        self.wind = wind
        if self._battery_j is None:
            self._battery_j = plan.battery_wh * 3600.0
        self._program = program
        if self.phase == "depleted":
            return True
        self._queue = queue
        self._transit = transit
        self._start(self._queue.pop(0) if self._queue else self._program)
        return True

    def _start(self, track: Track) -> None:
        self._track = track
        self._tau = 0.0
        self.position = (float(track.pos[0][0]), float(track.pos[0][1]), float(track.pos[0][2]))
        if not track.forever and track is not self._transit:  # a lap begins
            self._lap_energy0 = self.energy_used_j
            self._lap_time0 = self.sim_time_s
        self._set_phase()

    def _set_phase(self) -> None:
        if self.phase == "depleted" or self._track is None:
            return
        if self._track.forever:
            self.phase = "hover"
        elif self._track is self._transit:
            self.phase = "transit"
        else:
            self.phase = "loop"

    def _state(self) -> tuple[FloatArray, FloatArray]:
        """Position and ground velocity now."""
        if self._track is None:
            return np.asarray(self.position, dtype=float), np.zeros(3)
        pos, vel, _ = self._track.state_at(self._tau)
        return pos, vel

    # -- time ---------------------------------------------------------------------------------

    @property
    def battery_j(self) -> float | None:
        """Battery energy at take-off [J]; None before the first plan when none was given."""
        return self._battery_j

    @property
    def battery_left_j(self) -> float:
        if self._battery_j is None:
            return 0.0
        return max(self._battery_j - self.energy_used_j, 0.0)

    def advance(self, dt: float) -> None:
        """Fly ``dt`` seconds of simulated time (nothing happens while waiting or depleted)."""
        if dt < 0:
            raise ValueError(f"dt = {dt} s is negative; simulated time only runs forward")
        remaining = dt
        while remaining > 0 and self.phase not in ("waiting", "depleted"):
            track = self._track
            assert track is not None
            step = min(remaining, track.duration_s - self._tau)
            used = track.energy_at(self._tau + step) - track.energy_at(self._tau)
            if self._battery_j is not None and used > self.battery_left_j:
                target = track.energy_at(self._tau) + self.battery_left_j
                end = track.time_at_energy(target)
                self.sim_time_s += max(end - self._tau, 0.0)
                self._tau = end
                self.energy_used_j = self._battery_j
                self._place()
                self.phase = "depleted"
                return
            self._tau += step
            self.sim_time_s += step
            self.energy_used_j += used
            remaining -= step
            if not track.forever and self._tau >= track.duration_s - _EPS:
                self._next()
        self._place()

    def _place(self) -> None:
        if self._track is not None:
            pos, _, _ = self._track.state_at(self._tau)
            self.position = (float(pos[0]), float(pos[1]), float(pos[2]))

    def _next(self) -> None:
        """The current track is flown to its end: the next one (a lap is completed)."""
        track = self._track
        assert track is not None and self._program is not None
        if track is not self._transit:  # a lap
            self.loops_completed += 1
            self.last_loop_energy_j = self.energy_used_j - self._lap_energy0
            self.last_loop_s = self.sim_time_s - self._lap_time0
        self._start(self._queue.pop(0) if self._queue else self._program)

    # -- reporting ----------------------------------------------------------------------------

    def _now(self) -> tuple[float, float, float, float]:
        """Speed [m/s], power [W], |acceleration| [m/s^2] and thrust ratio now."""
        if self.phase in ("waiting", "depleted") or self._track is None:
            return 0.0, 0.0, 0.0, 0.0
        _, vel, j = self._track.state_at(self._tau)
        t = self._track
        return (
            float(np.linalg.norm(vel)),
            float(t.power[j]),
            float(np.linalg.norm(t.accel[j])),
            float(t.kappa[j]),
        )

    @property
    def speed_mps(self) -> float:
        return self._now()[0]

    @property
    def power_w(self) -> float:
        return self._now()[1]

    @property
    def accel_mps2(self) -> float:
        return self._now()[2]

    @property
    def thrust_ratio(self) -> float:
        return self._now()[3]

    @property
    def mean_power_w(self) -> float:
        """Mean power of the mode under the current plan [W] (a lap's energy over its time)."""
        return 0.0 if self._program is None else self._program.mean_power_w

    @property
    def battery_pct(self) -> float:
        if self._battery_j is None:
            return 100.0
        return 100.0 * self.battery_left_j / self._battery_j

    @property
    def predicted_endurance_left_min(self) -> float:
        """Battery left over the mean power of the mode [min]; 0 before a plan or when empty."""
        if self.mean_power_w <= 0 or self.phase == "depleted":
            return 0.0
        return self.battery_left_j / self.mean_power_w / 60.0

    def telemetry(self, network_id: str, uav_id: str) -> Telemetry:
        """The telemetry message of the current state."""
        x, y, z = self.position
        speed, power, accel, kappa = self._now()
        flying = self.phase not in ("waiting", "depleted")
        return Telemetry(
            uav_id=uav_id,
            network_id=network_id,
            mode=self.mode,
            phase=self.phase,
            position=Position(x=x, y=y, z=z),
            speed_mps=speed,
            power_w=power,
            energy_used_j=self.energy_used_j,
            battery_pct=self.battery_pct,
            plan_version=self.plan.version if self.plan is not None else None,
            loops_completed=self.loops_completed,
            predicted_endurance_left_min=self.predicted_endurance_left_min,
            sim_time_s=self.sim_time_s,
            accel_mps2=accel if flying else None,
            thrust_ratio=kappa if flying else None,
            last_loop_energy_j=self.last_loop_energy_j,
            last_loop_s=self.last_loop_s,
        )
