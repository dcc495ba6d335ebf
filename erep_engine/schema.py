"""The planning contract: ``PlanRequest`` in, ``Plan`` out.

These pydantic models are the one schema of the product: the body of ``POST /plan``, the JSON the
``erep plan`` command reads and prints, and (with the version fields of ``StoredPlan``) the Zenoh
payload pushed to the UAVs. Units are SI unless the field name says otherwise.
"""

from __future__ import annotations

import copy
import math
from typing import Annotated, Any, Literal, Self

import numpy as np
import numpy.typing as npt
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    WrapValidator,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from erep_engine.defaults import (
    ARTICLE_MCS_TABLE,
    ARTICLE_UAV,
    DEFAULT_FREQUENCY_HZ,
    DEFAULT_MAX_ACCEL_MPS2,
    DEFAULT_MAX_SPEED_MPS,
    DEFAULT_MIN_GAIN_PCT,
    DEFAULT_NOISE_DBM,
)
from erep_engine.geo import geodetic_to_enu

__all__ = [
    "ID_PATTERN",
    "MAX_COORDINATE_M",
    "Candidate",
    "CurveKind",
    "EnduranceMinutes",
    "EnergyModel",
    "EnergyPerLoop",
    "FapIn",
    "FapLink",
    "FixedTxPower",
    "GainsPct",
    "GeoPosition",
    "LoopFamily",
    "LoopKind",
    "LoopOption",
    "MaxEnduranceTxPower",
    "McsEntry",
    "MinFeasibleTxPower",
    "Plan",
    "PlanOptions",
    "PlanPosition",
    "PlanRequest",
    "Position",
    "PowerWatts",
    "RadioParams",
    "Rotor",
    "Trajectory",
    "TrajectoryKind",
    "UavParams",
    "Waypoint",
    "Wind",
    "example_request",
]

#: Identifiers of networks and FAPs: they become Zenoh key segments and URL path segments, so they
#: are restricted to letters, digits, ``.``, ``_`` and ``-``, starting with a letter or a digit.
ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"

Finite = Annotated[float, Field(allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Identifier = Annotated[str, Field(pattern=ID_PATTERN, examples=["demo"])]
LoopKind = Literal["T1", "T2", "T3"]
#: Continuous loops (docs/physics.md, section 3): their curve.
CurveKind = Literal["circle", "stadium", "ellipse"]
TrajectoryKind = Literal["T1", "T2", "T3", "circle", "stadium", "ellipse", "hover"]
#: The energy model of a plan: ``manoeuvre`` (thrust ratio, stops at corners) or ``article``.
EnergyModel = Literal["manoeuvre", "article"]
#: The rotor law of the blade-profile power (docs/physics.md, section 1).
Rotor = Literal["fixed_pitch", "constant_speed"]
#: The loops a plan may fly: the EREP loop, a continuous loop, or hovering at Pc.
LoopFamily = Literal["erep", "continuous", "hover"]
#: ``options.loop``: one family, or ``auto`` (the highest gain among them).
LoopOption = Literal["auto", "erep", "continuous", "hover"]


class _Input(BaseModel):
    """Input models refuse unknown keys: a misspelt option is an error, not a silent default."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class _Output(BaseModel):
    model_config = ConfigDict(frozen=True)


#: Largest coordinate magnitude [m]: 100 km, far beyond any Wi-Fi range, and small enough that
#: squared distances stay exact to well below a millimetre.
MAX_COORDINATE_M = 100_000.0
Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M, allow_inf_nan=False)]


class Position(_Input):
    """A point of the local east-north-up frame [m], each coordinate within +-100 km."""

    x: Coordinate
    y: Coordinate
    z: Coordinate


class GeoPosition(_Input):
    """A WGS84 point: latitude and longitude [deg], ellipsoidal height [m] (pymap3d's geodetic)."""

    lat_deg: Annotated[float, Field(ge=-90, le=90, allow_inf_nan=False)]
    lon_deg: Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)]
    alt_m: Coordinate


class PlanPosition(Position):
    """A point of the plan in the local frame [m], with its WGS84 position when the request has
    ``options.origin``."""

    model_config = ConfigDict(extra="ignore", frozen=True)

    geo: GeoPosition | None = None


def _position_kind(value: object) -> str:
    """``geo`` for a ``{lat_deg, lon_deg, alt_m}`` position, else ``local`` (x, y, z)."""
    if isinstance(value, GeoPosition):
        return "geo"
    keys = ("lat_deg", "lon_deg", "alt_m")
    return "geo" if isinstance(value, dict) and any(k in value for k in keys) else "local"


def _fap_position(value: object, _handler: object) -> Position | GeoPosition:
    """One of the two kinds, chosen by its keys: errors then name ``position.x`` or
    ``position.lat_deg`` (a tagged union would insert the tag in their path)."""
    if isinstance(value, Position | GeoPosition):
        return value
    if _position_kind(value) == "geo":
        return GeoPosition.model_validate(value)
    return Position.model_validate(value)


#: A FAP's position: x, y, z metres of the local frame, or WGS84 (needs ``options.origin``).
FapPosition = Annotated[
    Position | GeoPosition,
    WrapValidator(_fap_position),
]


class FapIn(_Input):
    """A flying access point: where it is and how much traffic it offers."""

    id: Identifier
    position: FapPosition = Field(
        description="x, y, z [m] of the local frame, or lat_deg, lon_deg, alt_m (WGS84) when "
        "the request has options.origin"
    )
    demand_mbps: NonNegative = Field(description="Offered traffic [Mbit/s]")

    @field_validator("position")
    @classmethod
    def _above_ground(cls, value: Position | GeoPosition) -> Position | GeoPosition:
        if isinstance(value, Position) and value.z < 0:
            raise ValueError(f"altitude z = {value.z} m is below the ground; z >= 0 is allowed")
        return value


#: A transmit power [dBm]: -100 dBm (0.1 pW) to 60 dBm (1 kW), beyond any FAP's radio; wider
#: values put the spheres' radii (10^(dBm/20)) out of float range.
TxDbm = Annotated[float, Field(ge=-100, le=60, allow_inf_nan=False)]


class _PowerLadder(_Input):
    """Transmit powers from ``start_dbm`` in ``step_db`` steps up to ``max_dbm``."""

    policy: str
    start_dbm: TxDbm = 0.0
    step_db: Annotated[float, Field(ge=0.01, le=60, allow_inf_nan=False)] = 1.0
    max_dbm: TxDbm = 20.0

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        if self.start_dbm > self.max_dbm:
            raise ValueError(
                f"start_dbm {self.start_dbm} is above max_dbm {self.max_dbm}; "
                "start_dbm <= max_dbm is allowed"
            )
        return self


class MinFeasibleTxPower(_PowerLadder):
    """Raise every FAP's transmit power from ``start_dbm`` by ``step_db`` until the spheres meet."""

    policy: Literal["min_feasible"] = "min_feasible"


class MaxEnduranceTxPower(_PowerLadder):
    """Plan every power from the minimum feasible one (searched as ``min_feasible`` does) up to
    ``max_dbm`` in ``step_db`` steps; the highest gain wins (ties: the lower power)."""

    policy: Literal["max_endurance"] = "max_endurance"


class FixedTxPower(_Input):
    """Use one given transmit power (the prototype's current version fixes 20 dBm)."""

    policy: Literal["fixed"] = "fixed"
    dbm: TxDbm = 20.0


class UavParams(_Input):
    """Rotary-wing UAV of Zeng et al. 2019 (eq. 12). Defaults: the article's UAV as printed.

    ``rotor_disc_area_m2``, ``tip_speed_mps`` and ``induced_velocity_mps`` null are derived as
    A = pi R^2, Utip = Omega R and v0 = sqrt(W / (2 rho A)); they default to the article's printed
    0.503 m^2, 120 m/s and 4.03 m/s, unless W, R, rho or Omega differ from the article's: then
    what is left out is derived.
    """

    weight_n: Positive = Field(ARTICLE_UAV["weight_n"], description="W, weight [N]")
    rotor_radius_m: Positive = Field(ARTICLE_UAV["rotor_radius_m"], description="R [m]")
    blade_angular_velocity_rad_s: Positive = Field(
        ARTICLE_UAV["blade_angular_velocity_rad_s"], description="Omega [rad/s]"
    )
    induced_power_correction: NonNegative = Field(
        ARTICLE_UAV["induced_power_correction"], description="k, incremental correction [-]"
    )
    profile_drag_coefficient: Positive = Field(
        ARTICLE_UAV["profile_drag_coefficient"], description="delta [-]"
    )
    air_density_kg_m3: Positive = Field(ARTICLE_UAV["air_density_kg_m3"], description="rho")
    rotor_solidity: Positive = Field(ARTICLE_UAV["rotor_solidity"], description="s [-]")
    fuselage_drag_ratio: NonNegative = Field(
        ARTICLE_UAV["fuselage_drag_ratio"], description="d0 [-]"
    )
    rotor_disc_area_m2: Positive | None = Field(
        ARTICLE_UAV["rotor_disc_area_m2"], description="A [m^2]; null: pi R^2"
    )
    tip_speed_mps: Positive | None = Field(
        ARTICLE_UAV["tip_speed_mps"], description="Utip [m/s]; null: Omega R"
    )
    induced_velocity_mps: Positive | None = Field(
        ARTICLE_UAV["induced_velocity_mps"],
        description="v0 [m/s], mean rotor induced velocity in hover; null: sqrt(W / (2 rho A))",
    )
    rotor: Rotor = Field(
        "fixed_pitch",
        description="Blade-profile power law under thrust changes: fixed_pitch (multirotor, "
        "T^1.5) or constant_speed (Zeng's helicopter); the manoeuvre model only",
    )
    max_accel_mps2: Annotated[float, Field(gt=0, le=20, allow_inf_nan=False)] = Field(
        DEFAULT_MAX_ACCEL_MPS2,
        description="Largest horizontal acceleration, tangential and centripetal together [m/s^2]",
    )
    max_speed_mps: Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)] = Field(
        DEFAULT_MAX_SPEED_MPS, description="Largest airspeed [m/s]"
    )

    @model_validator(mode="before")
    @classmethod
    def _derive_for_other_uavs(cls, data: object) -> object:
        """A UAV whose W, R, rho or Omega differs from the article's gets A, Utip and v0 derived
        unless it gives them: the printed values belong to the article's UAV only."""
        if not isinstance(data, dict):
            return data
        base = ("weight_n", "rotor_radius_m", "air_density_kg_m3", "blade_angular_velocity_rad_s")
        if any(k in data and data[k] != ARTICLE_UAV[k] for k in base):
            derived = ("rotor_disc_area_m2", "tip_speed_mps", "induced_velocity_mps")
            return {**{k: None for k in derived}, **data}
        return data


class McsEntry(_Input):
    """One row of the MCS table."""

    mcs: Annotated[int, Field(ge=0, le=1000)]
    min_snr_db: Annotated[float, Field(ge=-50, le=100, allow_inf_nan=False)]
    rate_mbps: Annotated[float, Field(gt=0, le=1e6, allow_inf_nan=False)]


#: The default rows, built once: models are frozen, so every default table shares them.
_ARTICLE_MCS_ROWS = tuple(
    McsEntry(mcs=m, min_snr_db=s, rate_mbps=r) for m, s, r in ARTICLE_MCS_TABLE
)


class RadioParams(_Input):
    """Free-space radio model of the FAP-relay links."""

    frequency_hz: Annotated[float, Field(ge=1e6, le=1e12, allow_inf_nan=False)] = (
        DEFAULT_FREQUENCY_HZ  # 1 MHz to 1 THz: a wavelength the FSPL's log10 can take
    )
    noise_dbm: Annotated[float, Field(ge=-200, le=30, allow_inf_nan=False)] = DEFAULT_NOISE_DBM
    mcs_table: list[McsEntry] = Field(
        default_factory=lambda: list(_ARTICLE_MCS_ROWS),
        min_length=1,
        max_length=64,
        description="Rows in any order: sorted by rate_mbps (then min_snr_db) on input; a FAP's "
        "target is the slowest row whose fair share covers its demand",
    )

    @field_validator("mcs_table")
    @classmethod
    def _by_rate(cls, table: list[McsEntry]) -> list[McsEntry]:
        """The rows sorted by rate (the planner's search needs it), whatever their order."""
        return sorted(table, key=lambda row: (row.rate_mbps, row.min_snr_db))


class Wind(_Input):
    """A steady, uniform wind: its speed and where it blows from, clockwise from north [deg]."""

    speed_mps: NonNegative = Field(description="Wind speed [m/s], below uav.max_speed_mps")
    from_deg: Annotated[float, Field(ge=0, lt=360, allow_inf_nan=False)] = Field(
        description="Direction the wind blows from, clockwise from north (meteorological) [deg]"
    )

    @property
    def vector(self) -> tuple[float, float, float]:
        """The air's velocity (east, north, up) [m/s]: it blows towards from_deg + 180."""
        theta = math.radians(self.from_deg)
        return (-self.speed_mps * math.sin(theta), -self.speed_mps * math.cos(theta), 0.0)


# Shared default instances (frozen models): a request that leaves them out does not rebuild them.
_DEFAULT_TX_POWER = MinFeasibleTxPower()
_DEFAULT_UAV = UavParams()
_DEFAULT_RADIO = RadioParams()


class PlanOptions(_Input):
    """How to plan. Every default is the article's (docs/model.md) unless stated."""

    geometry: Literal["exact", "grid"] = Field(
        "exact", description="exact: continuous slices; grid: the prototype's 1 m grid"
    )
    grid_step_m: Annotated[float, Field(ge=0.05, le=100, allow_inf_nan=False)] = 1.0
    tx_power: Annotated[
        MinFeasibleTxPower | FixedTxPower | MaxEnduranceTxPower, Field(discriminator="policy")
    ] = Field(default_factory=lambda: _DEFAULT_TX_POWER)
    min_separation_m: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = Field(
        2.0, description="Minimum 3-D distance between the relay and any FAP [m]"
    )
    snr_margin_db: Annotated[float, Field(ge=0, le=100, allow_inf_nan=False)] = 0.0
    turn_hover_s: Annotated[float, Field(ge=0, le=3600, allow_inf_nan=False)] = Field(
        1.0, description="Hover at each turn P1..P4 [s]; the article's energy model only"
    )
    energy_model: EnergyModel = Field(
        "manoeuvre",
        description="manoeuvre: thrust-ratio power, corners are stops (docs/physics.md); "
        "article: eq. (12) at V_me with turn_hover_s hovers at the turns (docs/model.md)",
    )
    loop: LoopOption = Field(
        "auto",
        description="erep: the article's loop (longest of T1, T2, T3); continuous: a smooth "
        "closed curve; hover: hover at Pc; auto: the highest gain of these",
    )
    demand_policy: Literal["reject", "cap"] = "reject"
    min_loop_length_m: Annotated[float, Field(ge=0, allow_inf_nan=False)] = Field(
        1.0, description="A longest loop shorter than this is no loop: the plan hovers at Pc"
    )
    min_gain_pct: Annotated[float, Field(ge=0, le=100, allow_inf_nan=False)] = Field(
        DEFAULT_MIN_GAIN_PCT,
        description="Smallest endurance gain [%] worth flying a loop for under loop auto: "
        "below it the relay hovers at Pc, with a warning; forced loops are flown as asked",
    )
    uav: UavParams = Field(default_factory=lambda: _DEFAULT_UAV)
    radio: RadioParams = Field(default_factory=lambda: _DEFAULT_RADIO)
    battery_wh: Annotated[float, Field(ge=1e-3, le=1e6, allow_inf_nan=False)] | None = Field(
        None, description="Battery energy [Wh], 1 mWh to 1 MWh; null: what lasts 30 min of hovering"
    )
    wind: Wind | None = Field(None, description="Steady wind; null: still air")
    origin: GeoPosition | None = Field(
        None,
        description="WGS84 point of the local frame's origin (x east, y north, z up, pymap3d's "
        "ENU); with it FAPs may be given as lat_deg, lon_deg, alt_m and the plan carries geo "
        "positions",
    )

    @field_validator("wind")
    @classmethod
    def _flyable_wind(cls, wind: Wind | None, info: ValidationInfo) -> Wind | None:
        uav = info.data.get("uav")
        if wind is not None and uav is not None and wind.speed_mps >= uav.max_speed_mps:
            raise ValueError(
                f"wind.speed_mps {wind.speed_mps:g} m/s is at or above uav.max_speed_mps "
                f"{uav.max_speed_mps:g} m/s: the UAV cannot hold its position; a wind below "
                "uav.max_speed_mps is allowed"
            )
        return wind


_DEFAULT_OPTIONS = PlanOptions()


#: The example of ``PlanRequest`` in its JSON schema (and so in the OpenAPI document).
_EXAMPLE_REQUEST: dict[str, Any] = {
    "network_id": "demo",
    "faps": [
        {"id": "fap-1", "position": {"x": 0, "y": 0, "z": 10}, "demand_mbps": 100},
        {"id": "fap-2", "position": {"x": 20, "y": 0, "z": 10}, "demand_mbps": 100},
        {"id": "fap-3", "position": {"x": 10, "y": 15, "z": 12}, "demand_mbps": 100},
    ],
}


class PlanRequest(_Input):
    """FAP positions and demands of one network, and how to plan its relay."""

    network_id: Identifier
    faps: list[FapIn] = Field(min_length=1, max_length=10_000)
    options: PlanOptions = Field(default_factory=lambda: _DEFAULT_OPTIONS)

    @field_validator("faps")
    @classmethod
    def _unique_ids(cls, faps: list[FapIn]) -> list[FapIn]:
        seen: set[str] = set()
        for fap in faps:
            if fap.id in seen:
                raise ValueError(f"FAP id {fap.id!r} appears twice; FAP ids must be unique")
            seen.add(fap.id)
        return faps

    @model_validator(mode="after")
    def _geographic(self) -> PlanRequest:
        """Geographic FAP positions need an origin, and must fall inside the engine's bound."""
        errors: list[InitErrorDetails] = []
        origin = self.options.origin
        geo = [k for k, f in enumerate(self.faps) if isinstance(f.position, GeoPosition)]
        if geo and origin is None:
            for k in geo:
                errors.append(_field_error(
                    ("faps", k, "position"), "origin_missing",
                    "a geographic position (lat_deg, lon_deg, alt_m) needs options.origin, the "
                    "WGS84 point of the local frame's origin; give options.origin, or x, y, z "
                    "in metres",
                ))  # fmt: skip
        elif geo:
            local = self.fap_positions()
            for k in geo:
                x, y, z = local[k] + 0.0  # no "-0"
                far = max(abs(x), abs(y), abs(z))
                if far > MAX_COORDINATE_M:
                    errors.append(_field_error(
                        ("faps", k, "position"), "too_far",
                        f"FAP {self.faps[k].id!r} is at ({x:.0f}, {y:.0f}, {z:.0f}) m from "
                        f"options.origin; each coordinate within +-{MAX_COORDINATE_M:.0f} m "
                        "(MAX_COORDINATE_M) is allowed",
                    ))  # fmt: skip
                elif z < 0:
                    errors.append(_field_error(
                        ("faps", k, "position"), "below_ground",
                        f"FAP {self.faps[k].id!r} is z = {z:.3f} m in the frame of options."
                        "origin, below its ground plane; z >= 0 (alt_m above the origin's "
                        "tangent plane) is allowed",
                    ))  # fmt: skip
        if errors:
            raise ValidationError.from_exception_data("PlanRequest", errors)
        return self

    def fap_positions(self) -> npt.NDArray[np.float64]:
        """The FAPs' positions in the local frame, (n, 3) [m]: x, y, z as given, or the ENU
        position of a geographic one relative to ``options.origin``."""
        out = np.empty((len(self.faps), 3))
        geo = np.array([isinstance(f.position, GeoPosition) for f in self.faps])
        for k, fap in enumerate(self.faps):
            p = fap.position
            out[k] = (p.x, p.y, p.z) if isinstance(p, Position) else (p.lat_deg, p.lon_deg, p.alt_m)
        origin = self.options.origin
        if geo.any() and origin is not None:
            lat, lon, alt = out[geo].T
            enu = geodetic_to_enu(lat, lon, alt, origin.lat_deg, origin.lon_deg, origin.alt_m)
            out[geo] = np.column_stack(enu)
        return out

    model_config = ConfigDict(
        extra="forbid",
        frozen=True,
        json_schema_extra={"examples": [_EXAMPLE_REQUEST]},
    )


def _field_error(loc: tuple[str | int, ...], kind: str, message: str) -> InitErrorDetails:
    return InitErrorDetails(type=PydanticCustomError(kind, message), loc=loc, input=None)


def example_request() -> dict[str, Any]:
    """The README's example request: three FAPs at vec-a's positions, 100 Mbit/s each, every
    option at its default (a fresh copy, the caller may change it).

    >>> PlanRequest.model_validate(example_request()).network_id
    'demo'
    """
    return copy.deepcopy(_EXAMPLE_REQUEST)


class FapLink(_Output):
    """What the plan gives one FAP."""

    id: str
    demand_mbps: float = Field(description="Demand served [Mbit/s] (capped if demand_policy=cap)")
    mcs: int
    target_snr_db: float
    range_m: float = Field(description="Radius of the FAP's sphere at tx_power_dbm [m]")
    fair_share_mbps: float = Field(description="Rate of the MCS divided by the number of FAPs")
    position: PlanPosition | None = Field(
        None, description="Where the FAP is: local frame [m], and WGS84 with an origin"
    )


class Waypoint(_Output):
    """A point of the loop as flown, with the time hovered there [s] and the ground speed there."""

    x: float
    y: float
    z: float
    hover_s: float = 0.0
    speed_mps: float = Field(0.0, description="Ground speed at this point [m/s]; 0 at a stop")
    leg_speed_mps: float | None = Field(
        None,
        description="Cruise ground speed [m/s] of the straight leg leaving this point (its "
        "plateau between the accelerating and braking ramps, each leg its own in wind); null "
        "on continuous curves, where speed_mps is the target, and when hovering",
    )
    heading_deg: float | None = Field(
        None,
        description="Heading (of the air-relative velocity), clockwise from north [deg], where "
        "the wind makes it differ from the track (crab); null otherwise",
    )
    geo: GeoPosition | None = Field(None, description="WGS84 position; null: no options.origin")


class GainsPct(_Output):
    """Endurance gain over hovering at Pc [%] of one loop under each model: the article's claim
    and the manoeuvre model under both rotor laws (the uncertainty band)."""

    article: float
    constant_speed: float
    fixed_pitch: float


class Trajectory(_Output):
    """The loop as flown: the EREP loop Pc, P1, P2, Pc, P3, P4, Pc (article, Algorithm 1), a
    closed curve (``circle``, ``stadium``, ``ellipse``) as a dense polyline, or ``hover`` at Pc."""

    kind: TrajectoryKind
    waypoints: list[Waypoint]
    length_m: float
    loop_duration_s: float


class Candidate(_Output):
    """One candidate loop, whether it could be flown, and its gains."""

    loop: LoopFamily = "erep"
    kind: TrajectoryKind
    length_m: float
    speed_mps: float = Field(0.0, description="Cruise (EREP loop) or mean (curve) speed [m/s]")
    gains_pct: GainsPct | None = Field(None, description="null when the loop cannot be flown")
    valid: bool = True
    reason: str | None = None
    waypoints: list[Waypoint] = Field(
        default_factory=list, description="The points of the loop as it would be flown"
    )


class PowerWatts(_Output):
    hover: float = Field(description="Hover baseline power [W]: P(0), or P(|w|) in wind")
    cruise: float = Field(description="P(speed_mps), eq. (12) at that airspeed [W]")
    mean: float = Field(description="Mean power of the loop as flown [W]")


class EnergyPerLoop(_Output):
    erep: float = Field(description="Energy of one loop flown [J]")
    hover_baseline: float = Field(description="Energy of hovering at Pc for the same time [J]")


class EnduranceMinutes(_Output):
    erep: float
    hover_baseline: float


class Plan(_Output):
    """The relay's plan for one network (article, Algorithm 1)."""

    network_id: str
    geometry: Literal["exact", "grid"]
    tx_power_dbm: float
    faps: list[FapLink]
    altitude_m: float
    gwp_position: PlanPosition = Field(
        description="Pc: centroid of the largest slice, GWP hover point"
    )
    slice_area_m2: float = Field(description="Area of the largest slice (grid: points x step^2)")
    trajectory: Trajectory
    energy_model: EnergyModel
    loop: LoopFamily = Field(description="The loop flown (auto resolved)")
    gains_pct: GainsPct = Field(description="The flown loop's gain under each model")
    min_feasible_tx_power_dbm: float | None = Field(
        description="Lowest power of the search that gives a plan (null under policy fixed)"
    )
    speed_mps: float = Field(
        description="Cruise speed [m/s]: V_me (article), the loop's best cruise (EREP loop), "
        "the mean speed (curve), 0 (hover under the manoeuvre model)"
    )
    uav: UavParams = Field(description="The UAV the powers were computed for (from the request)")
    turn_hover_s: float = Field(description="Hover time at each turn P1..P4 [s]")
    max_range_speed_mps: float = Field(description="V_mr, the speed maximising V/P(V) [m/s]")
    power_w: PowerWatts
    energy_per_loop_j: EnergyPerLoop
    endurance_gain_pct: float
    battery_wh: float
    endurance_min: EnduranceMinutes
    candidates: list[Candidate]
    warnings: list[str] = Field(default_factory=list)
    origin: GeoPosition | None = Field(
        None, description="options.origin of the request: the WGS84 origin of x, y, z"
    )
    min_separation_m: float | None = Field(
        None, description="options.min_separation_m of the request [m]"
    )
    wind: Wind | None = Field(
        None,
        description="options.wind of the request: the wind the plan is flown in; null: still air",
    )
