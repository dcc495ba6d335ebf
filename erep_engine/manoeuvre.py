"""Propulsion power with any acceleration, and the energy of loops whose corners are stops.

Eq. (12) of Zeng et al. [1] is for straight, level, unaccelerated flight (thrust T = W). Keeping
the thrust general in the momentum and blade-element terms behind it gives the power at any
acceleration through the thrust ratio kappa = |a - g_vec| / g (docs/physics.md, section 1):

    P = max(0, P_blade + P_induced + P_parasite + m a . v_air)

with two laws for the blade-profile term: ``constant_speed`` (Zeng's helicopter: rotor speed and
pitch fixed) and ``fixed_pitch`` (a multirotor whose rotor speed grows as sqrt(kappa), so the
profile power follows T^1.5 [2]). kappa = 1 and a = 0 give eq. (12) exactly for both.

A straight leg between two corners is flown from rest to rest: accelerate at a_max to the leg's
peak speed min(V_cruise, sqrt(a_max L)), cruise, brake at a_max (docs/physics.md, section 2).

References
----------
[1] Y. Zeng, J. Xu, R. Zhang, "Energy minimization for wireless communication with rotary-wing
    UAV", IEEE Trans. Wireless Commun. 18(4), 2329-2345, 2019, doi:10.1109/TWC.2019.2902559.
[2] Z. Liu, R. Sengupta, A. Kurzhanskiy, "A power consumption model for multi-rotor small
    unmanned aircraft systems", ICUAS 2017, pp. 310-315, doi:10.1109/ICUAS.2017.7991310.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from erep_engine.propulsion import rotor_constants
from erep_engine.schema import Rotor, UavParams

__all__ = [
    "GRAVITY_MPS2",
    "Rotor",
    "best_cruise_speed",
    "flight_power",
    "leg_energy",
    "leg_peak_speed",
    "leg_speed_at",
    "loop_energy",
    "power_at",
    "stop_energy",
    "thrust_ratio",
]

FloatArray = npt.NDArray[np.float64]
ArrayLike = npt.ArrayLike


#: Gravitational acceleration g [m/s^2], as in docs/model.md (m = W / g = 2.041 kg for W = 20 N).
GRAVITY_MPS2 = 9.8


def thrust_ratio(accel: ArrayLike) -> FloatArray:
    """kappa = |a - g_vec| / g [-] for accelerations ``accel`` (..., 3) [m/s^2], g_vec = (0, 0, -g).

    >>> thrust_ratio([0.0, 0.0, 0.0]).item()
    1.0
    >>> round(thrust_ratio([3.0, 0.0, 0.0]).item(), 6)  # sqrt(1 + (3 / 9.8)^2)
    1.045806
    """
    a = np.asarray(accel, dtype=float)
    lift = a + np.array([0.0, 0.0, GRAVITY_MPS2])  # a - g_vec
    kappa: FloatArray = np.sqrt(np.sum(lift * lift, axis=-1)) / GRAVITY_MPS2
    return kappa


def power_at(
    speed: ArrayLike, kappa: ArrayLike, work_w: ArrayLike, uav: UavParams, rotor: Rotor
) -> FloatArray:
    """Propulsion power [W] at airspeed ``speed`` [m/s], thrust ratio ``kappa`` [-] and work rate
    ``work_w`` = m a . v_air [W] (broadcast together), clipped at 0 (no energy recovered).

    >>> uav = UavParams()
    >>> round(power_at(0.0, 1.0, 0.0, uav, "fixed_pitch").item(), 3)  # hover, eq. (13) of [1]
    168.484
    >>> round(power_at(10.2125, 1.0, 0.0, uav, "constant_speed").item(), 3)  # P(V_me)
    126.003
    """
    c = rotor_constants(uav)
    v = np.asarray(speed, dtype=float)
    k = np.asarray(kappa, dtype=float)
    ratio = v * v / (2 * c.induced_velocity_mps**2)  # V^2 / (2 v0^2)
    # sqrt(kappa^2 + ratio^2) - ratio, written without cancellation at high speed
    inflow = k * k / (np.sqrt(k * k + ratio * ratio) + ratio)
    induced = c.induced_power_w * k * np.sqrt(inflow)  # [1] eq. (12) term 2, thrust kappa W
    tip2 = c.tip_speed_mps**2
    if rotor == "constant_speed":
        blade = c.blade_profile_power_w * (1 + 3 * v * v / tip2)  # [1] eq. (12) term 1
    else:
        # Rotor speed ~ sqrt(kappa): profile power ~ T^1.5 ([2], eq. 5), advance ratio ~ 1/kappa.
        blade = c.blade_profile_power_w * k**1.5 * (1 + 3 * v * v / (tip2 * k))
    drag = 0.5 * c.fuselage_drag_ratio * c.air_density_kg_m3 * c.rotor_solidity
    parasite = drag * c.rotor_disc_area_m2 * v**3  # [1] eq. (12) term 3
    power: FloatArray = np.maximum(blade + induced + parasite + np.asarray(work_w, float), 0.0)
    return power


def flight_power(v_air: ArrayLike, accel: ArrayLike, uav: UavParams, rotor: Rotor) -> FloatArray:
    """Propulsion power [W] at air-relative velocity ``v_air`` (..., 3) [m/s] and acceleration
    ``accel`` (..., 3) [m/s^2]: P(|v_air|, kappa) + m a . v_air, clipped at 0 (docs/physics.md).

    Vectorised over the leading axes (they broadcast). kappa = 1, a = 0 is eq. (12) of [1].

    >>> uav = UavParams()
    >>> round(flight_power([10.2125, 0, 0], [0, 0, 0], uav, "fixed_pitch").item(), 3)
    126.003
    >>> flight_power(np.zeros((4, 3)), np.zeros(3), uav, "constant_speed").shape
    (4,)
    >>> # braking hard from 10 m/s: the work term exceeds the power; nothing is recovered
    >>> flight_power([10.0, 0, 0], [-20.0, 0, 0], uav, "constant_speed").item()
    0.0
    """
    v = np.asarray(v_air, dtype=float)
    a = np.asarray(accel, dtype=float)
    mass = uav.weight_n / GRAVITY_MPS2  # m = W / g
    speed = np.sqrt(np.sum(v * v, axis=-1))
    work = mass * np.sum(a * v, axis=-1)  # d/dt of the kinetic energy in the air frame
    return power_at(speed, thrust_ratio(a), work, uav, rotor)


#: Gauss-Legendre nodes and weights on [-1, 1] for the speed-change integrals.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


def _ramp_energy(
    peak: FloatArray,
    a_max: float,
    direction: FloatArray,
    wind: FloatArray,
    uav: UavParams,
    rotor: Rotor,
) -> FloatArray:
    """Energy [J] of speeding up from rest to ``peak`` (...,) plus braking back, at a_max along
    the level unit ``direction`` (..., 3) in ``wind`` (3,): int_0^peak (P_up + P_down) dV / a_max
    by Gauss-Legendre. The thrust ratio is sqrt(1 + a_max^2 / g^2) throughout; the work term is
    +-m a_max (V - u . w), the along-track air speed times the acceleration."""
    speeds = 0.5 * peak[..., None] * (_GL_X + 1)  # (..., k) ground speeds
    w_par = (direction @ wind)[..., None]  # (..., 1)
    w_perp2 = np.maximum(float(wind @ wind) - w_par * w_par, 0.0)
    along = speeds - w_par  # air speed along the track
    airspeed = np.sqrt(along * along + w_perp2)
    kappa = np.hypot(1.0, a_max / GRAVITY_MPS2)
    work = (uav.weight_n / GRAVITY_MPS2) * a_max * along  # m a . v_air
    both = power_at(airspeed, kappa, work, uav, rotor) + power_at(
        airspeed, kappa, -work, uav, rotor
    )
    energy: FloatArray = 0.5 * peak * np.sum(both * _GL_W, axis=-1) / a_max  # dt = dV / a_max
    return energy


def leg_peak_speed(length: ArrayLike, v_cruise: ArrayLike, a_max: float) -> FloatArray:
    """Peak speed [m/s] of a rest-to-rest leg: min(V_cruise, sqrt(a_max L)).

    >>> leg_peak_speed([3.0, 100.0], 10.0, 3.0).tolist()
    [3.0, 10.0]
    """
    peak: FloatArray = np.minimum(
        np.asarray(v_cruise, float), np.sqrt(a_max * np.asarray(length, float))
    )
    return peak


def leg_speed_at(
    distance: ArrayLike, length: ArrayLike, v_cruise: ArrayLike, a_max: float
) -> FloatArray:
    """Ground speed [m/s] at ``distance`` [m] from the start of a rest-to-rest leg of ``length``
    [m] cruised at ``v_cruise`` [m/s] (all three broadcast).

    >>> leg_speed_at([0.0, 1.5, 50.0, 100.0], 100.0, 3.0, 3.0).tolist()
    [0.0, 3.0, 3.0, 0.0]
    """
    length_ = np.asarray(length, float)
    s = np.clip(np.asarray(distance, float), 0.0, length_)
    peak = leg_peak_speed(length_, v_cruise, a_max)
    ramp = np.sqrt(2 * a_max * np.minimum(s, length_ - s))  # v^2 = 2 a s while speeding up
    speed: FloatArray = np.minimum(ramp, peak)
    return speed


def leg_energy(
    length: ArrayLike,
    v_cruise: ArrayLike,
    a_max: float,
    uav: UavParams,
    rotor: Rotor,
    direction: ArrayLike = (1.0, 0.0, 0.0),
    wind: ArrayLike = (0.0, 0.0, 0.0),
) -> tuple[FloatArray, FloatArray]:
    """Energy [J] and time [s] of level rest-to-rest legs of ``length`` [m] (broadcast with
    ``v_cruise`` [m/s] and the unit ``direction`` (..., 3)), in a steady ``wind`` (3,) [m/s].

    Accelerate at ``a_max`` [m/s^2] to the peak min(V_cruise, sqrt(a_max L)), cruise, brake at
    ``a_max``; the power along the profile is ``flight_power`` at the air-relative velocity.

    >>> e, t = leg_energy(100.0, 10.2125, 3.0, UavParams(), "constant_speed")
    >>> round(float(t), 3), round(float(e - 126.003 * t), 1)  # 100 m at V_me, then the stop cost
    (13.196, 164.2)
    """
    length_ = np.asarray(length, float)
    cruise = np.asarray(v_cruise, float)
    u = np.asarray(direction, float)
    w = np.asarray(wind, float)
    shape = np.broadcast_shapes(length_.shape, cruise.shape, u.shape[:-1])
    length_ = np.broadcast_to(length_, shape)
    u = np.broadcast_to(u, (*shape, 3))
    peak = leg_peak_speed(length_, cruise, a_max)
    ramps = _ramp_energy(peak, a_max, u, w, uav, rotor)
    cruise_m = np.maximum(length_ - peak * peak / a_max, 0.0)
    safe = np.where(peak > 0, peak, 1.0)
    cruise_s = np.where(peak > 0, cruise_m / safe, 0.0)
    cruise_w = flight_power(peak[..., None] * u - w, np.zeros(3), uav, rotor)
    energy: FloatArray = ramps + cruise_s * cruise_w
    time: FloatArray = 2 * peak / a_max + cruise_s
    return energy, time


def stop_energy(
    speed: ArrayLike, a_max: float, uav: UavParams, rotor: Rotor
) -> tuple[FloatArray, FloatArray]:
    """Energy [J] and time [s] of braking from ``speed`` [m/s] to rest at ``a_max`` and back:
    a polygon corner or a reversal (docs/physics.md, section 2).

    >>> e, t = stop_energy(10.2125, 1.0, UavParams(), "constant_speed")
    >>> round(float(t), 1), round(float(e - 126.003 * t), 1)  # time, penalty over cruising
    (20.4, 402.0)
    """
    v = np.asarray(speed, float)
    u = np.broadcast_to(np.array([1.0, 0.0, 0.0]), (*v.shape, 3))
    energy = _ramp_energy(v, a_max, u, np.zeros(3), uav, rotor)
    time: FloatArray = 2 * v / a_max
    return energy, time


def loop_energy(
    lengths: ArrayLike,
    v_cruise: ArrayLike,
    a_max: float,
    uav: UavParams,
    rotor: Rotor,
    directions: ArrayLike = (1.0, 0.0, 0.0),
    wind: ArrayLike = (0.0, 0.0, 0.0),
) -> tuple[FloatArray, FloatArray]:
    """Energy [J] and time [s] of a loop of rest-to-rest legs ``lengths`` (n,) [m] flown at
    cruise speeds ``v_cruise`` (one, (n,), or (..., 1) for several speeds at once), with no dwell
    at the stops: the sums of ``leg_energy`` over the last axis.

    >>> side = 20 * 2**0.5  # the square inscribed in a circle of 20 m
    >>> e, t = loop_energy([side] * 4, 6.9, 3.0, UavParams(), "constant_speed")
    >>> round(100 * (168.484 * float(t) / float(e) - 1), 1)  # gain over hovering [%]
    11.2
    """
    e, t = leg_energy(lengths, v_cruise, a_max, uav, rotor, directions, wind)
    energy: FloatArray = np.sum(e, axis=-1)
    time: FloatArray = np.sum(t, axis=-1)
    return energy, time


def best_cruise_speed(
    lengths: ArrayLike,
    a_max: float,
    uav: UavParams,
    rotor: Rotor,
    max_speed: float,
    directions: ArrayLike = (1.0, 0.0, 0.0),
    wind: ArrayLike = (0.0, 0.0, 0.0),
    min_speed: float = 0.0,
) -> float:
    """The single cruise speed [m/s] at least ``min_speed`` that maximises the gain over
    hovering of a loop of rest-to-rest legs, i.e. minimises its mean power (a bounded 1-D search
    by zooming scans; each leg peaks at min(cruise, sqrt(a_max L)), so speeds above the longest
    leg's cap are moot, and a loop whose longest leg cannot reach ``min_speed`` takes that cap).

    >>> round(best_cruise_speed([20 * 2**0.5] * 4, 3.0, UavParams(), "constant_speed", 20.0), 1)
    6.9
    >>> # a 4 m loop does not pay: its best cruise tends to 0 unless held at a floor
    >>> best_cruise_speed([1.0] * 4, 3.0, UavParams(), "fixed_pitch", 20.0, min_speed=1.0)
    1.0
    """
    legs = np.asarray(lengths, float)
    top = min(max_speed, float(np.sqrt(a_max * np.max(legs)))) if legs.size else 0.0
    if top <= 0:
        return 0.0
    if min_speed >= top:
        return top

    def mean_power(v: FloatArray) -> FloatArray:
        e, t = loop_energy(legs, v[..., None], a_max, uav, rotor, directions, wind)
        result: FloatArray = e / t
        return result

    # Three vectorised scans, each zooming in on the best point of the last, then a parabola.
    floor = max(min_speed, 0.0)
    lo, hi, count = floor, top, 16
    for _ in range(3):
        grid = np.linspace(lo, hi, count + 1)[1:] if lo == 0 else np.linspace(lo, hi, count)
        values = mean_power(grid)
        k = int(np.argmin(values))
        step = grid[1] - grid[0]
        lo, hi = max(grid[k] - step, floor), min(grid[k] + step, top)
    if 0 < k < grid.size - 1:
        f0, f1, f2 = values[k - 1 : k + 2]
        denom = f0 - 2 * f1 + f2
        if denom > 0:
            return float(grid[k] + 0.5 * step * (f0 - f2) / denom)
    return float(grid[k])
