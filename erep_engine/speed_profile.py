"""Speed profiles along closed curves that minimise the mean power, and their exact energy.

On a level circle of radius rho flown at constant speed V the acceleration is V^2 / rho,
perpendicular to the velocity (work term 0), and kappa = sqrt(1 + (V^2 / (rho g))^2): the best
speed V* is below V_me (docs/physics.md, section 3). Along a general curve (or a circle in wind)
the mean power sum P_i dt_i / sum dt_i is a ratio: Dinkelbach's iteration [1] makes it separable,
so every vertex takes the ground speed minimising (P(V, kappa) - lambda) / V there, searched on a
grid and refined by a parabola. Over a closed loop the work term m a . v_air integrates to the
change of the air-frame kinetic energy, zero, so it is left out of the search and priced after.
A forward-backward pass then bounds the tangential acceleration so that the total (tangential and
centripetal together) stays within a_max, and the profile is priced exactly with
``flight_power`` at each chord's mid-point.

References
----------
[1] W. Dinkelbach, "On nonlinear fractional programming", Management Science 13(7), 492-498,
    1967, doi:10.1287/mnsc.13.7.492.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from erep_engine.curves import CurveSamples
from erep_engine.flight import FlownLoop, crab_headings, hover_baseline_power
from erep_engine.manoeuvre import GRAVITY_MPS2, flight_power, power_at
from erep_engine.schema import Rotor, UavParams

__all__ = ["circle_speed", "fly_curve", "price_curve"]

FloatArray = npt.NDArray[np.float64]

#: Ground speeds searched per vertex.
_GRID = 48


def circle_speed(
    radius: float, uav: UavParams, rotor: Rotor, a_max: float = math.inf
) -> tuple[float, float]:
    """Best constant speed V* [m/s] on a level circle of ``radius`` [m] in still air, and P(V*)
    [W], with the centripetal acceleration V^2 / radius at most ``a_max`` (docs/physics.md, 3).

    >>> v, p = circle_speed(10.0, UavParams(), "constant_speed")
    >>> round(v, 2), round(p, 1)
    (6.59, 143.8)
    """
    top = min(uav.max_speed_mps, math.sqrt(a_max * radius))
    v = np.linspace(top / 400, top, 400)
    kappa = np.hypot(1.0, v * v / (radius * GRAVITY_MPS2))
    p = power_at(v, kappa, 0.0, uav, rotor)
    k = int(np.argmin(p))
    lo, hi = v[max(k - 1, 0)], v[min(k + 1, v.size - 1)]
    fine = np.linspace(lo, hi, 201)
    pf = power_at(fine, np.hypot(1.0, fine * fine / (radius * GRAVITY_MPS2)), 0.0, uav, rotor)
    j = int(np.argmin(pf))
    return float(fine[j]), float(pf[j])


def price_curve(
    curve: CurveSamples,
    speeds: FloatArray,
    uav: UavParams,
    rotor: Rotor,
    wind: FloatArray,
    article: bool = False,
) -> tuple[float, float]:
    """Energy [J] and time [s] of one lap of ``curve`` at the ground ``speeds`` of its vertices.

    Each chord is flown at the mean of its ends' speeds, with the tangential acceleration that
    changes one into the other and the centripetal one of the curve there. ``article``: the
    article's eq. (12) at the airspeed only (kappa 1, no work term), the article's claim.
    """
    p = curve.points
    ds = np.linalg.norm(np.diff(p, axis=0), axis=1)
    v0, v1 = speeds[:-1], speeds[1:]
    vm = 0.5 * (v0 + v1)
    dt = ds / vm
    tangent = curve.tangents[:-1] + curve.tangents[1:]
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0], np.zeros(ds.size)])
    curvature = 0.5 * (curve.curvature[:-1] + curve.curvature[1:])
    v_air = vm[:, None] * tangent - wind
    if article:
        power = power_at(np.linalg.norm(v_air, axis=1), 1.0, 0.0, uav, rotor)
    else:
        a_t = (v1 * v1 - v0 * v0) / (2 * ds)
        accel = a_t[:, None] * tangent + (vm * vm * curvature)[:, None] * normal
        power = flight_power(v_air, accel, uav, rotor)
    return float(np.sum(power * dt)), float(np.sum(dt))


def _limit_tangential(speeds: FloatArray, ds: FloatArray, a_t: float) -> FloatArray:
    """The highest speeds (cyclic, one per vertex, each at most the given one) whose changes along
    every chord keep |dV/dt| = |V_1^2 - V_0^2| / (2 ds) within ``a_t``: V_k^2 is bounded by
    V_j^2 + 2 a_t (s_k - s_j) from every earlier vertex j (speeding up) and every later one
    (braking), a running minimum over two laps each way."""
    n = speeds.size
    s = np.concatenate([[0.0], np.cumsum(ds)])
    total = s[-1]
    s2 = np.concatenate([s[:-1], s[:-1] + total])  # two laps
    v2 = np.concatenate([speeds, speeds]) ** 2
    fwd = 2 * a_t * s2 + np.minimum.accumulate(v2 - 2 * a_t * s2)
    r = (2 * total - s2)[::-1]  # distance measured backwards
    bwd = (2 * a_t * r + np.minimum.accumulate(v2[::-1] - 2 * a_t * r))[::-1]
    limit = np.minimum(np.minimum(fwd[n:], fwd[:n]), np.minimum(bwd[:n], bwd[n:]))
    result: FloatArray = np.sqrt(np.clip(np.minimum(limit, speeds**2), 0.0, None))
    return result


def _smoothing(ds: FloatArray, scale: float) -> FloatArray:
    """Row-normalised Gaussian weights (k, k) along the closed curve's arc length."""
    s = np.concatenate([[0.0], np.cumsum(ds)])
    total, s = s[-1], s[:-1]
    d = np.abs(s[:, None] - s[None, :])
    d = np.minimum(d, total - d)
    w = np.exp(-0.5 * (d / scale) ** 2) * (0.5 * (ds + np.roll(ds, 1)))[None, :]
    weights: FloatArray = w / np.sum(w, axis=1)[:, None]
    return weights


def _best_speeds(
    curve: CurveSamples, uav: UavParams, rotor: Rotor, wind: FloatArray, a_max: float
) -> FloatArray:
    """Ground speed at each vertex (without the closing repeat) minimising the mean power."""
    p = curve.points
    ds = np.linalg.norm(np.diff(p, axis=0), axis=1)
    weight = 0.5 * (ds + np.roll(ds, 1))  # path length each vertex stands for
    t = curve.tangents[:-1]
    kappa_c = np.abs(curve.curvature[:-1])
    top = uav.max_speed_mps + float(np.linalg.norm(wind))
    grid = np.linspace(top / _GRID, top, _GRID)
    v_air = grid[None, :, None] * t[:, None, :] - wind  # (k, g, 3)
    airspeed = np.linalg.norm(v_air, axis=2)
    lateral = grid[None, :] ** 2 * kappa_c[:, None]
    kappa = np.hypot(1.0, lateral / GRAVITY_MPS2)
    power = power_at(airspeed, kappa, 0.0, uav, rotor)
    bad = (lateral > a_max * (1 - 1e-9)) | (airspeed > uav.max_speed_mps)
    power = np.where(bad, np.inf, power)
    per_m = power / grid  # energy per metre at each speed
    rows = np.arange(t.shape[0])
    lam = float(np.min(power))
    for _ in range(30):
        best = np.argmin(per_m - lam / grid, axis=1)
        time = weight / grid[best]
        new = float(np.sum(power[rows, best] * time) / np.sum(time))
        if abs(new - lam) <= 1e-10 * lam:
            break
        lam = new
    f = per_m - lam / grid
    inner = np.clip(best, 1, _GRID - 2)
    f0, f1, f2 = f[rows, inner - 1], f[rows, inner], f[rows, inner + 1]
    with np.errstate(invalid="ignore"):
        denom = f0 - 2 * f1 + f2
        ok = np.isfinite(denom) & (denom > 0) & (best == inner)
        shift = np.where(ok, 0.5 * (f0 - f2) / np.where(ok, denom, 1.0), 0.0)
    step = grid[1] - grid[0]
    speeds: FloatArray = grid[best] + np.clip(shift, -1.0, 1.0) * step
    # the parabola must not cross the lateral limit
    cap = np.sqrt(a_max / np.maximum(kappa_c, 1e-300)) * (1 - 1e-9)
    return np.minimum(speeds, cap)


#: Smoothing lengths of the pointwise profile, as fractions of L / (2 pi), and tangential
#: accelerations [m/s^2] tried for curves of varying curvature (the best priced one is flown).
_SCALES = (0.12, 0.25, 0.5)
_TANGENTIAL = (0.5, 1.0, 1.5, 3.0)


def fly_curve(
    curve: CurveSamples, uav: UavParams, rotor: Rotor, wind: FloatArray, a_max: float
) -> FlownLoop:
    """The closed ``curve`` flown with the ground-speed profile minimising its mean power, the
    total acceleration within ``a_max`` [m/s^2] (constant V* on a circle in still air).

    Elsewhere the pointwise Dinkelbach speeds are smoothed along the curve and bounded in
    tangential acceleration a_t (the centripetal part then within sqrt(a_max^2 - a_t^2)); the
    best of a few smoothing lengths and a_t, priced exactly, is flown.

    >>> from erep_engine.curves import Stadium, stadium_samples
    >>> circle = stadium_samples(Stadium(np.zeros(2), np.zeros(2), 20.0, 10.0))
    >>> flown = fly_curve(circle, UavParams(), "constant_speed", np.zeros(3), math.inf)
    >>> round(100 * flown.gain, 1), round(flown.speed_mps, 2)  # docs/physics.md, section 3
    (26.5, 8.55)
    """
    k = curve.points.shape[0] - 1
    curv = np.abs(curve.curvature[:-1])
    ds = np.linalg.norm(np.diff(curve.points, axis=0), axis=1)
    length = float(np.sum(ds))
    if not np.any(wind != 0) and curve.kind == "circle":
        v, _ = circle_speed(1.0 / float(curv[0]), uav, rotor, a_max)
        profiles = [np.full(k, v)]
    else:
        # each vertex's lateral limit uses its neighbours' curvature too (chords average them)
        near = np.maximum(np.maximum(curv, np.roll(curv, 1)), np.roll(curv, -1))
        target = _best_speeds(curve, uav, rotor, wind, a_max)
        profiles = []
        for scale in _SCALES:
            smooth = _smoothing(ds, scale * length / (2 * math.pi)) @ target
            for a_t in _TANGENTIAL:
                if a_t >= a_max:
                    continue
                lateral = math.sqrt(a_max * a_max - a_t * a_t) if math.isfinite(a_max) else a_max
                cap = np.sqrt(lateral / np.maximum(near, 1e-300))
                profiles.append(_limit_tangential(np.minimum(smooth, cap), ds, a_t))
    best: tuple[float, float, FloatArray] | None = None
    for speeds in profiles:
        closed = np.append(speeds, speeds[0])
        energy, time = price_curve(curve, closed, uav, rotor, wind)
        if best is None or energy / time < best[0] / best[1]:
            best = (energy, time, closed)
    assert best is not None
    energy, time, closed = best
    return FlownLoop(
        curve.points,
        closed,
        np.zeros(k + 1),
        crab_headings(closed[:, None] * curve.tangents, wind, curve.tangents),
        length,
        time,
        energy,
        hover_baseline_power(uav, wind),
        length / time,
    )
