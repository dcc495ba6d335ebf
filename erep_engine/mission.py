"""Mission files of a plan: a QGroundControl plan, a ``QGC WPL 110`` mission and GeoJSON.

Pure functions of a ``Plan`` that has a geographic origin (``options.origin``); they build dicts
and text, the callers write them. The mission an autopilot flies (PX4 or ArduPilot, MAVLink
mission protocol) is:

1. take off at home (the origin) to the loop's altitude;
2. set the ground speed to the plan's (again wherever a waypoint's speed differs);
3. fly to Pc, then the loop P1, P2, Pc, P3, P4, Pc, holding ``hover_s`` at each turn;
4. jump back to P1 ``loops - 1`` times (the loop flown ``loops`` times: by default as many as fit
   in the predicted endurance less a reserve, ``MISSION_RESERVE``); a plan without a loop
   loiters at Pc for that time instead;
5. return to launch.

Altitudes are relative to home (``MAV_FRAME_GLOBAL_RELATIVE_ALT``): a point's ellipsoidal height
minus the origin's.

References
----------
[1] QGroundControl, "Plan File Format" (``.plan``, mission version 2, ``SimpleItem``), QGC user
    guide, developer section "File Formats".
[2] MAVLink common message set: ``MAV_CMD_NAV_TAKEOFF`` (22), ``MAV_CMD_NAV_WAYPOINT`` (16),
    ``MAV_CMD_NAV_LOITER_TIME`` (19), ``MAV_CMD_DO_CHANGE_SPEED`` (178), ``MAV_CMD_DO_JUMP`` (177),
    ``MAV_CMD_NAV_RETURN_TO_LAUNCH`` (20); ``MAV_FRAME_GLOBAL`` (0), ``MAV_FRAME_MISSION`` (2),
    ``MAV_FRAME_GLOBAL_RELATIVE_ALT`` (3). The ``QGC WPL 110`` text format: MAVLink "File
    Formats", "Mission Plain-Text File Format".
[3] RFC 7946, "The GeoJSON Format" (positions are longitude, latitude, altitude; exterior rings
    counter-clockwise).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from erep_engine.errors import InvalidRequestError, NoOriginError
from erep_engine.geo import enu_to_geodetic
from erep_engine.region import discs_at, slice_outline
from erep_engine.schema import GeoPosition, Plan, PlanPosition, Waypoint

__all__ = [
    "MAV_CMD",
    "MAV_FRAME",
    "MISSION_RESERVE",
    "MissionFormat",
    "MissionItem",
    "NoOriginError",
    "geojson",
    "mission_items",
    "mission_text",
    "planned_loops",
    "qgc_plan",
    "slice_boundary",
    "wpl_text",
]

#: The mission file formats ``mission_text`` writes.
MissionFormat = Literal["qgc", "wpl", "geojson"]

FloatArray = npt.NDArray[np.float64]

#: MAVLink commands used by the mission [2].
MAV_CMD = {
    "NAV_WAYPOINT": 16,
    "NAV_LOITER_TIME": 19,
    "NAV_RETURN_TO_LAUNCH": 20,
    "NAV_TAKEOFF": 22,
    "DO_JUMP": 177,
    "DO_CHANGE_SPEED": 178,
}
#: MAVLink frames used by the mission [2].
MAV_FRAME = {"GLOBAL": 0, "MISSION": 2, "GLOBAL_RELATIVE_ALT": 3}

#: Share of the predicted endurance kept for take-off, transit and landing: the loops flown fill
#: the rest. (PX4's and ArduPilot's low-battery failsafes act at 15 % to 25 % by default.)
MISSION_RESERVE = 0.2

#: QGroundControl's ``vehicleType`` of a multirotor (MAV_TYPE_QUADROTOR) and ``firmwareType`` of
#: a generic autopilot (MAV_AUTOPILOT_GENERIC: QGC picks PX4 or ArduPilot when it uploads) [1].
_QGC_VEHICLE_QUADROTOR = 2
_QGC_FIRMWARE_GENERIC = 0
#: ``DO_CHANGE_SPEED`` param 1: ground speed [2].
_SPEED_TYPE_GROUND = 1


@dataclass(frozen=True)
class MissionItem:
    """One MAVLink mission item: command, frame, the 7 params (x = lat, y = lon, z = alt)."""

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]


def _origin(plan: Plan) -> GeoPosition:
    if plan.origin is None:
        raise NoOriginError(
            f"plan of network {plan.network_id!r} has no options.origin: mission files need the "
            "WGS84 origin of its x, y, z; plan again with options.origin "
            '({"lat_deg", "lon_deg", "alt_m"})'
        )
    return plan.origin


def _geo(origin: GeoPosition, points: FloatArray) -> FloatArray:
    """(lat, lon, ellipsoidal height) of local points (k, 3)."""
    lat, lon, alt = enu_to_geodetic(
        points[:, 0], points[:, 1], points[:, 2], origin.lat_deg, origin.lon_deg, origin.alt_m
    )
    return np.column_stack([lat, lon, alt])


def _wp_geo(origin: GeoPosition, points: Sequence[Waypoint] | Sequence[PlanPosition]) -> FloatArray:
    """(lat, lon, ellipsoidal height) of the plan's points: the WGS84 positions the plan carries,
    or computed from x, y, z when it lacks them."""
    if all(w.geo is not None for w in points):
        return np.array([[w.geo.lat_deg, w.geo.lon_deg, w.geo.alt_m] for w in points if w.geo])
    return _geo(origin, np.array([[w.x, w.y, w.z] for w in points]))


def planned_loops(plan: Plan, reserve: float = MISSION_RESERVE) -> int:
    """How many loops fit in the predicted EREP endurance less ``reserve`` (at least 1).

    >>> from erep_engine import plan, example_request
    >>> article = {"energy_model": "article", "loop": "erep"}
    >>> p = plan({**example_request(), "options": article})  # a 4.63 s loop, 31.07 min
    >>> planned_loops(p)
    321
    """
    duration = plan.trajectory.loop_duration_s
    if duration <= 0:
        return 1
    return max(1, math.floor(plan.endurance_min.erep * 60 * (1 - reserve) / duration))


def _speed(plan: Plan, waypoints: Sequence[Waypoint], k: int) -> float:
    """The speed towards waypoint ``k``: its own ``speed_mps`` if it has one, else the cruise
    ``leg_speed_mps`` of the leg arriving there (the previous waypoint's), else the plan's."""
    own = waypoints[k].speed_mps
    if own > 0:
        return own
    leg = waypoints[k - 1].leg_speed_mps if len(waypoints) > 1 else None
    return leg if leg is not None and leg > 0 else plan.speed_mps


def mission_items(plan: Plan, loops: int | None = None) -> list[MissionItem]:
    """The mission of a plan as MAVLink items (home not included; the first item is sequence 1).

    ``loops``: how many times the loop is flown (default ``planned_loops(plan)``).
    ``NoOriginError`` for a plan without an origin; ``InvalidRequestError`` for ``loops < 1``.
    """
    origin = _origin(plan)
    if loops is not None and loops < 1:
        raise InvalidRequestError(f"loops {loops}: at least 1 loop is allowed")
    n_loops = planned_loops(plan) if loops is None else loops
    rel = MAV_FRAME["GLOBAL_RELATIVE_ALT"]
    waypoints = plan.trajectory.waypoints
    geo = _wp_geo(origin, waypoints)
    alt = geo[:, 2] - origin.alt_m  # relative to home
    nan = math.nan
    items = [
        MissionItem(
            MAV_CMD["NAV_TAKEOFF"],
            rel,
            (0.0, 0.0, 0.0, nan, origin.lat_deg, origin.lon_deg, float(alt[0])),
        )
    ]
    speed: float | None = None

    def fly_to(k: int, hold_s: float) -> None:
        nonlocal speed
        wanted = _speed(plan, waypoints, k)
        if speed is None or abs(wanted - speed) > 1e-9:
            change = (float(_SPEED_TYPE_GROUND), wanted, -1.0, 0.0, 0.0, 0.0, 0.0)
            items.append(MissionItem(MAV_CMD["DO_CHANGE_SPEED"], MAV_FRAME["MISSION"], change))
            speed = wanted
        lat, lon = float(geo[k, 0]), float(geo[k, 1])
        items.append(
            MissionItem(
                MAV_CMD["NAV_WAYPOINT"], rel, (hold_s, 0.0, 0.0, nan, lat, lon, float(alt[k]))
            )
        )

    if plan.trajectory.kind == "hover" or len(waypoints) < 2:
        fly_to(0, 0.0)
        loiter_s = plan.endurance_min.erep * 60 * (1 - MISSION_RESERVE)
        lat, lon = float(geo[0, 0]), float(geo[0, 1])
        items.append(
            MissionItem(
                MAV_CMD["NAV_LOITER_TIME"], rel, (loiter_s, 0.0, 0.0, nan, lat, lon, float(alt[0]))
            )
        )
    else:
        fly_to(0, waypoints[0].hover_s)  # Pc, where every loop starts and ends
        first = len(items) + 1  # sequence number of P1 (home is 0)
        for k in range(1, len(waypoints)):
            fly_to(k, waypoints[k].hover_s)
        if n_loops > 1:
            jump = (float(first), float(n_loops - 1), 0.0, 0.0, 0.0, 0.0, 0.0)
            items.append(MissionItem(MAV_CMD["DO_JUMP"], MAV_FRAME["MISSION"], jump))
    items.append(MissionItem(MAV_CMD["NAV_RETURN_TO_LAUNCH"], MAV_FRAME["MISSION"], (0.0,) * 7))
    return items


def _json_number(value: float) -> float | None:
    return None if math.isnan(value) else value


def qgc_plan(plan: Plan, loops: int | None = None) -> dict[str, Any]:
    """The mission as a QGroundControl ``.plan`` document (``fileType`` "Plan") [1].

    Each item is a ``SimpleItem`` whose ``doJumpId`` is its sequence number, which is what the
    ``DO_JUMP`` item's param 1 names; NaN params are ``null``, as QGroundControl writes them.
    """
    origin = _origin(plan)
    items = []
    for seq, item in enumerate(mission_items(plan, loops), start=1):
        entry: dict[str, Any] = {
            "type": "SimpleItem",
            "autoContinue": True,
            "command": item.command,
            "doJumpId": seq,
            "frame": item.frame,
            "params": [_json_number(p) for p in item.params],
        }
        if item.frame == MAV_FRAME["GLOBAL_RELATIVE_ALT"]:
            entry |= {"Altitude": item.params[6], "AltitudeMode": 1, "AMSLAltAboveTerrain": None}
        items.append(entry)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "EREP central station",
        "mission": {
            "version": 2,
            "firmwareType": _QGC_FIRMWARE_GENERIC,
            "vehicleType": _QGC_VEHICLE_QUADROTOR,
            "cruiseSpeed": plan.speed_mps,
            "hoverSpeed": plan.speed_mps,
            "globalPlanAltitudeMode": 1,  # relative to home
            "plannedHomePosition": [origin.lat_deg, origin.lon_deg, origin.alt_m],
            "items": items,
        },
        "geoFence": {"version": 2, "circles": [], "polygons": []},
        "rallyPoints": {"version": 2, "points": []},
    }


def _wpl_number(value: float) -> str:
    return "nan" if math.isnan(value) else f"{value:.10f}".rstrip("0").rstrip(".")


def wpl_text(plan: Plan, loops: int | None = None) -> str:
    """The mission as ``QGC WPL 110`` text [2]: line 0 the home position (absolute altitude),
    then one tab-separated line per item (seq, current, frame, command, param1-4, lat, lon, alt,
    autocontinue)."""
    origin = _origin(plan)
    home = MissionItem(
        MAV_CMD["NAV_WAYPOINT"],
        MAV_FRAME["GLOBAL"],
        (0.0, 0.0, 0.0, 0.0, origin.lat_deg, origin.lon_deg, origin.alt_m),
    )
    lines = ["QGC WPL 110"]
    for seq, item in enumerate([home, *mission_items(plan, loops)]):
        fields = [str(seq), "1" if seq == 0 else "0", str(item.frame), str(item.command)]
        fields += [_wpl_number(p) for p in item.params] + ["1"]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"


def slice_boundary(plan: Plan) -> FloatArray:
    """The feasible slice at the loop's altitude: the boundary (k, 2) [m] of the FAPs' discs
    there, a closed ring (``region.slice_outline``); empty when the plan has no FAP positions or
    the discs do not meet."""
    if any(f.position is None for f in plan.faps):
        return np.empty((0, 2))
    centres = np.array(
        [[f.position.x, f.position.y, f.position.z] for f in plan.faps if f.position]
    )
    radii = np.array([f.range_m for f in plan.faps])
    discs = discs_at(plan.altitude_m, centres, radii * (1 + 1e-12))
    return slice_outline(discs) if discs is not None else np.empty((0, 2))


def _lonlat(row: Sequence[float]) -> list[float]:
    return [float(row[1]), float(row[0]), float(row[2])]


def geojson(plan: Plan) -> dict[str, Any]:
    """The plan as a GeoJSON FeatureCollection [3]: each FAP and Pc as Points, the loop as a
    LineString, the feasible slice's boundary as a Polygon; every feature's properties name the
    plan (id, version, network), its speeds and gains."""
    origin = _origin(plan)
    common: dict[str, Any] = {
        "network_id": plan.network_id,
        "plan_id": str(getattr(plan, "plan_id", "")) or None,
        "version": getattr(plan, "version", None),
        "trajectory": plan.trajectory.kind,
        "speed_mps": plan.speed_mps,
        "max_range_speed_mps": plan.max_range_speed_mps,
        "endurance_gain_pct": plan.endurance_gain_pct,
        "tx_power_dbm": plan.tx_power_dbm,
    }
    common["gains_pct"] = plan.gains_pct.model_dump()
    features: list[dict[str, Any]] = []

    def feature(kind: str, geometry: dict[str, Any], **props: Any) -> None:
        features.append(
            {
                "type": "Feature",
                "geometry": geometry,
                "properties": {"kind": kind, **props, **common},
            }
        )

    for fap in plan.faps:
        if fap.position is None:
            continue
        where = _wp_geo(origin, [fap.position])
        feature(
            "fap",
            {"type": "Point", "coordinates": _lonlat(where[0])},
            id=fap.id,
            demand_mbps=fap.demand_mbps,
            mcs=fap.mcs,
            range_m=fap.range_m,
        )
    pc = plan.gwp_position
    where = _wp_geo(origin, [pc])
    feature("gwp", {"type": "Point", "coordinates": _lonlat(where[0])}, name="Pc")
    loop = _wp_geo(origin, plan.trajectory.waypoints)
    if len(loop) >= 2:
        feature(
            "loop",
            {"type": "LineString", "coordinates": [_lonlat(r) for r in loop]},
            length_m=plan.trajectory.length_m,
            loop_duration_s=plan.trajectory.loop_duration_s,
            altitude_m=plan.altitude_m,
        )
    ring = slice_boundary(plan)
    if len(ring) >= 4:
        points = np.column_stack([ring, np.full(len(ring), plan.altitude_m)])
        geo = _geo(origin, points)
        coords = [_lonlat(r) for r in geo]
        coords[-1] = coords[0]  # closed exactly, not to rounding
        feature(
            "slice",
            {"type": "Polygon", "coordinates": [coords]},
            altitude_m=plan.altitude_m,
            area_m2=plan.slice_area_m2,
        )
    return {"type": "FeatureCollection", "features": features}


def mission_text(plan: Plan, fmt: MissionFormat, loops: int | None = None) -> str:
    """The mission file of a plan as text, ending with a newline: ``wpl_text``, or the JSON of
    ``qgc_plan`` or ``geojson`` (indented). ``loops`` as for ``mission_items`` (not GeoJSON)."""
    if fmt == "wpl":
        return wpl_text(plan, loops)
    doc = qgc_plan(plan, loops) if fmt == "qgc" else geojson(plan)
    return json.dumps(doc, allow_nan=False, indent=2) + "\n"
