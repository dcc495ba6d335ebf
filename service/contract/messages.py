"""The wire contract of the station: every message that UAVs and HTTP clients read or write.

The plan itself is the engine's ``Plan`` (one schema for the CLI, HTTP and Zenoh); the station
stores it as a numbered version of its network (``StoredPlan``) and pushes that same JSON on
``erep/<network_id>/plan``. UAV agents report ``Telemetry``; the station answers the bodies below.
Pure pydantic: no I/O, no Zenoh, no HTTP framework.
"""

from __future__ import annotations

from datetime import datetime
from typing import Literal
from uuid import UUID

from pydantic import BaseModel, ConfigDict, Field
from pydantic.config import JsonDict

from erep_engine.schema import ID_PATTERN, Plan, Position, TrajectoryKind

__all__ = [
    "PROBLEM_TYPE_PREFIX",
    "PUBLIC_KEY_PATTERN",
    "AckStatus",
    "AgentMode",
    "BusStatus",
    "EnrolledUav",
    "FieldError",
    "FlightPhase",
    "Health",
    "NetworkPage",
    "NetworkSummary",
    "PlanAck",
    "PlanRefusal",
    "PlanUav",
    "PlanUavState",
    "PlanUavs",
    "PlanVersion",
    "PlanVersionPage",
    "PlannerStatus",
    "Problem",
    "Readiness",
    "RejectedCounts",
    "StationKey",
    "StoreStatus",
    "StoredPlan",
    "Telemetry",
    "UavKeyIn",
    "UavList",
    "UavStatus",
    "problem_type",
]

#: How a simulated UAV flies: ``erep`` flies the plan's loop, ``hover`` is the GWP baseline.
AgentMode = Literal["erep", "hover"]

#: What a simulated UAV is doing: ``waiting`` for a first plan (on the ground), flying the ``loop``,
#: in ``hover`` at the GWP point, in ``transit`` to a newer plan's loop, or ``depleted`` (landed).
FlightPhase = Literal["waiting", "loop", "hover", "transit", "depleted"]


class StoredPlan(Plan):
    """A plan as stored by the station: the ``Plan`` plus its identity and version."""

    plan_id: UUID
    version: int = Field(ge=1, description="1, 2, 3... per network_id, never reused")
    created_at: datetime


class Telemetry(BaseModel):
    """What a UAV reports on ``erep/<network_id>/uav/<uav_id>/telemetry`` (JSON)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    uav_id: str = Field(pattern=ID_PATTERN)
    network_id: str = Field(pattern=ID_PATTERN)
    mode: AgentMode
    phase: FlightPhase
    position: Position
    speed_mps: float = Field(ge=0, allow_inf_nan=False, description="Ground speed [m/s]")
    power_w: float = Field(ge=0, allow_inf_nan=False, description="Propulsion power now [W]")
    energy_used_j: float = Field(ge=0, allow_inf_nan=False, description="Since take-off [J]")
    battery_pct: float = Field(ge=0, le=100, allow_inf_nan=False, description="State of charge")
    plan_version: int | None = Field(None, description="Version of the plan flown; null: none")
    loops_completed: int = Field(0, ge=0)
    predicted_endurance_left_min: float = Field(
        ge=0, allow_inf_nan=False, description="Battery left over the mean power of the mode"
    )
    sim_time_s: float = Field(ge=0, allow_inf_nan=False, description="Simulated time flown [s]")
    accel_mps2: float | None = Field(
        None, ge=0, allow_inf_nan=False, description="Measured acceleration |a| now [m/s^2]"
    )
    thrust_ratio: float | None = Field(
        None, ge=0, allow_inf_nan=False, description="Thrust ratio kappa = |a - g| / g now [-]"
    )
    last_loop_energy_j: float | None = Field(
        None, ge=0, allow_inf_nan=False, description="Energy of the last completed loop [J]"
    )
    last_loop_s: float | None = Field(
        None, ge=0, allow_inf_nan=False, description="Duration of the last completed loop [s]"
    )


#: A UAV's answer to a plan: flying it, or refusing it (and still flying the one before).
AckStatus = Literal["accepted", "rejected"]


class PlanAck(BaseModel):
    """What a UAV puts, signed, on ``erep/<network_id>/uav/<uav_id>/ack`` for each verified plan
    it receives: as in the MAVLink mission protocol, a plan is taken whole or refused."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    uav_id: str = Field(pattern=ID_PATTERN)
    network_id: str = Field(pattern=ID_PATTERN)
    version: int = Field(ge=1, le=2**63 - 1, description="The plan version answered")
    plan_id: UUID | None = None
    status: AckStatus
    reason: str | None = Field(None, max_length=300, description="Why it was refused")


class PlanRefusal(BaseModel):
    """The last plan a UAV refused, and why."""

    model_config = ConfigDict(frozen=True)

    version: int
    reason: str
    at: datetime = Field(description="When the station received the refusal")


class UavStatus(BaseModel):
    """A live UAV of a network, as the station sees it (``GET /networks/{id}/uavs``)."""

    model_config = ConfigDict(frozen=True)

    uav_id: str
    network_id: str
    online_since: datetime = Field(description="When the station first took its signed telemetry")
    telemetry: Telemetry | None = Field(None, description="The latest telemetry; null: none yet")
    telemetry_received_at: datetime | None = None
    acknowledged_version: int | None = Field(
        None, description="The newest plan version it acknowledged flying; null: none yet"
    )
    last_refusal: PlanRefusal | None = Field(None, description="The last plan it refused")


class RejectedCounts(BaseModel):
    """Zenoh messages of a network the station refused to take, by reason, since it started."""

    model_config = ConfigDict(frozen=True)

    unsigned: int = Field(0, ge=0, description="Telemetry or acks without a signature")
    forged: int = Field(0, ge=0, description="Signatures that do not hold (altered, other key)")
    unenrolled: int = Field(0, ge=0, description="Messages and tokens of UAVs not enrolled")
    malformed: int = Field(0, ge=0, description="Payloads that are not the message of their key")
    replayed: int = Field(0, ge=0, description="Signed messages not newer than the last taken")
    over_limit: int = Field(0, ge=0, description="UAVs beyond EREP_MAX_UAVS_PER_NETWORK")


_EXAMPLE: JsonDict = {
    "network_id": "demo",
    "uavs": [
        {
            "uav_id": "relay-1",
            "network_id": "demo",
            "online_since": "2026-01-01T12:00:00Z",
            "telemetry": {
                "uav_id": "relay-1",
                "network_id": "demo",
                "mode": "erep",
                "phase": "loop",
                "position": {"x": 10.0, "y": 27.3, "z": 11.0},
                "speed_mps": 10.2125,
                "power_w": 126.003,
                "energy_used_j": 40321.5,
                "battery_pct": 86.7,
                "plan_version": 1,
                "loops_completed": 9,
                "predicted_endurance_left_min": 33.9,
                "sim_time_s": 300.0,
            },
            "telemetry_received_at": "2026-01-01T12:00:06Z",
            "acknowledged_version": 1,
            "last_refusal": None,
        }
    ],
    "rejected": {
        "unsigned": 0,
        "forged": 0,
        "unenrolled": 0,
        "malformed": 0,
        "replayed": 0,
        "over_limit": 0,
    },
}


class UavList(BaseModel):
    """The live UAVs of one network, sorted by ``uav_id`` (``GET /networks/{id}/uavs``)."""

    network_id: str
    uavs: list[UavStatus] = Field(
        description="Enrolled UAVs whose signed telemetry is fresh (EREP_UAV_STALE_S)"
    )
    rejected: RejectedCounts = Field(
        default_factory=RejectedCounts, description="What the station refused for this network"
    )

    model_config = ConfigDict(json_schema_extra={"examples": [_EXAMPLE]})


#: Where a live UAV stands with one plan version (``GET /plans/{plan_id}/uavs``).
PlanUavState = Literal["flying", "refused", "behind", "ahead"]


class PlanUav(BaseModel):
    """One live UAV of the plan's network and the plan version it acknowledged."""

    model_config = ConfigDict(frozen=True)

    uav_id: str
    state: PlanUavState = Field(
        description="`flying`: it acknowledged this version; `refused`: it refused this version "
        "(and flies its acknowledged one); `behind`: it flies an older version or none yet; "
        "`ahead`: it flies a newer one"
    )
    acknowledged_version: int | None = Field(
        description="The newest version it acknowledged flying; null: none yet"
    )
    refusal: str | None = Field(None, description="Why it refused this version, if it did")


class PlanUavs(BaseModel):
    """Which live UAVs of a network fly a stored plan's version (``GET /plans/{plan_id}/uavs``),
    from their signed acknowledgements."""

    model_config = ConfigDict(
        frozen=True,
        json_schema_extra={
            "examples": [
                {
                    "plan_id": "3f1c2a4e-8d55-4c1b-9a0e-0b6f3c1d2e4f",
                    "network_id": "demo",
                    "version": 2,
                    "flying": ["relay-1"],
                    "uavs": [
                        {"uav_id": "relay-1", "state": "flying", "acknowledged_version": 2,
                         "refusal": None},
                        {"uav_id": "relay-2", "state": "behind", "acknowledged_version": 1,
                         "refusal": None},
                    ],
                }
            ]
        },
    )  # fmt: skip

    plan_id: UUID
    network_id: str
    version: int = Field(ge=1)
    flying: list[str] = Field(description="The live UAVs that acknowledged this version, by id")
    uavs: list[PlanUav] = Field(description="Every live UAV of the network, by id")

    @classmethod
    def of(cls, plan: StoredPlan, uavs: list[UavStatus]) -> PlanUavs:
        """Where each of ``uavs`` (the network's live UAVs) stands with ``plan``."""
        rows: list[PlanUav] = []
        for uav in sorted(uavs, key=lambda u: u.uav_id):
            acked = uav.acknowledged_version
            refusal = uav.last_refusal
            state: PlanUavState
            if acked == plan.version:
                state = "flying"
            elif refusal is not None and refusal.version == plan.version:
                state = "refused"
            elif acked is not None and acked > plan.version:
                state = "ahead"
            else:
                state = "behind"
            rows.append(
                PlanUav(
                    uav_id=uav.uav_id,
                    state=state,
                    acknowledged_version=acked,
                    refusal=refusal.reason if state == "refused" and refusal else None,
                )
            )
        return cls(
            plan_id=plan.plan_id,
            network_id=plan.network_id,
            version=plan.version,
            flying=[row.uav_id for row in rows if row.state == "flying"],
            uavs=rows,
        )


class _Body(BaseModel):
    model_config = ConfigDict(frozen=True)


#: A raw 32-byte Ed25519 public key in standard base64 (44 characters, one ``=``).
PUBLIC_KEY_PATTERN = r"^[A-Za-z0-9+/]{42}[AEIMQUYcgkosw048]=$"


class StationKey(_Body):
    """The station's plan-signing public key (``GET /station/key``): give it to each agent
    (``erep agent --station-key``)."""

    model_config = ConfigDict(
        frozen=True,
        json_schema_extra={
            "examples": [
                {
                    "algorithm": "Ed25519",
                    "public_key": "11qYAYKxCrfVS/7TyWQHOg7hcvPapiMlrwIaaPcHURo=",
                    "fingerprint": "SHA256:21fe31dfa154a261626bf854046fd227",
                }
            ]
        },
    )

    algorithm: Literal["Ed25519"] = "Ed25519"
    public_key: str = Field(pattern=PUBLIC_KEY_PATTERN, description="Raw public key, base64")
    fingerprint: str = Field(description="SHA256: and 32 hex digits of the raw key's digest")


class UavKeyIn(BaseModel):
    """Body of ``PUT /networks/{network_id}/uavs/{uav_id}/key``: the UAV's public key, as its
    agent prints it at start (``erep agent --key-file``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    public_key: str = Field(
        pattern=PUBLIC_KEY_PATTERN,
        description="Raw 32-byte Ed25519 public key, base64",
        examples=["11qYAYKxCrfVS/7TyWQHOg7hcvPapiMlrwIaaPcHURo="],
    )


class EnrolledUav(_Body):
    """A UAV whose signed telemetry and acks the station takes."""

    model_config = ConfigDict(
        frozen=True,
        json_schema_extra={
            "examples": [
                {
                    "network_id": "demo",
                    "uav_id": "relay-1",
                    "public_key": "11qYAYKxCrfVS/7TyWQHOg7hcvPapiMlrwIaaPcHURo=",
                    "fingerprint": "SHA256:21fe31dfa154a261626bf854046fd227",
                    "enrolled_at": "2026-01-01T12:00:00Z",
                }
            ]
        },
    )

    network_id: str
    uav_id: str
    public_key: str
    fingerprint: str
    enrolled_at: datetime


class PlanVersion(_Body):
    """One stored version of a network's plan, in brief (the full plan: ``GET /plans/{id}``)."""

    plan_id: UUID
    network_id: str
    version: int = Field(ge=1)
    created_at: datetime
    endurance_gain_pct: float
    trajectory_kind: TrajectoryKind
    altitude_m: float
    fap_count: int = Field(ge=1)


class PlanVersionPage(_Body):
    """A page of a network's plan versions, newest first."""

    network_id: str
    items: list[PlanVersion]
    total: int = Field(ge=0, description="Versions stored for the network")
    limit: int
    offset: int
    next_offset: int | None = Field(description="Offset of the next page; null on the last page")


class NetworkSummary(_Body):
    """A network known to the station and its latest plan version."""

    network_id: str
    latest_version: int = Field(ge=1)
    latest_plan_id: UUID
    updated_at: datetime


class NetworkPage(_Body):
    """A page of networks, ordered by network id."""

    items: list[NetworkSummary]
    total: int = Field(ge=0)
    limit: int
    offset: int
    next_offset: int | None


class Health(_Body):
    """The process is alive and serving."""

    status: Literal["ok"] = "ok"
    version: str


class StoreStatus(_Body):
    """The plan store as ``/readyz`` sees it."""

    ok: bool
    journal_mode: Literal["wal"] = "wal"
    error: str | None = Field(None, description="Why it fails, when it does")


class BusStatus(_Body):
    """The Zenoh session as ``/readyz`` sees it (the fields after ``error`` while it is open)."""

    ok: bool
    enabled: bool = True
    error: str | None = Field(None, description="Why it fails, when it does")
    mode: str | None = Field(None, description="router, peer or client")
    session: Literal["open", "closed"] | None = None
    zid: str | None = Field(None, description="Zenoh id of the station's session")
    listen: list[str] | None = Field(None, description="Endpoints it listens on")
    connect: list[str] | None = Field(None, description="Endpoints it connects to")
    routers: int | None = Field(None, ge=0, description="Routers connected")
    peers: int | None = Field(None, ge=0, description="Peers connected")
    live_uavs: int | None = Field(None, ge=0, description="UAVs with a liveliness token now")
    networks_cached: int | None = Field(None, ge=0)
    plans_published: int | None = Field(None, ge=0, description="Plans pushed since start")
    publish_failures: int | None = Field(None, ge=0)
    last_error: str | None = None


class PlannerStatus(_Body):
    """The planning workers as ``/readyz`` sees them."""

    mode: Literal["processes", "threads"]
    workers: int = Field(ge=1, description="Plans computed at once")
    timeout_s: float
    timeouts: int = Field(ge=0, description="Plans stopped for taking too long")
    workers_replaced: int = Field(ge=0, description="Worker processes killed and replaced")
    refused_busy: int = Field(0, ge=0, description="Requests refused: EREP_MAX_QUEUED_PLANS waited")
    pending: int = Field(
        0, ge=0, description="Requests admitted and not answered yet: planning or waiting"
    )
    max_queued: int | None = Field(
        None, ge=0, description="EREP_MAX_QUEUED_PLANS: most requests waiting (null: no bound)"
    )


class Readiness(_Body):
    """Whether the station can serve: its store and, when enabled, its Zenoh session."""

    status: Literal["ready", "unavailable"]
    store: StoreStatus
    bus: BusStatus
    planner: PlannerStatus = Field(description="Worker processes or threads that plan")


class FieldError(_Body):
    """One invalid field of a request: where (``loc``), what is wrong (``msg``) and its kind."""

    loc: list[str | int]
    msg: str
    type: str


#: Every problem ``type`` of the station is ``urn:erep:problem:<code>``.
PROBLEM_TYPE_PREFIX = "urn:erep:problem:"


def problem_type(code: str) -> str:
    """The problem ``type`` URI of a code.

    >>> problem_type("infeasible")
    'urn:erep:problem:infeasible'
    """
    return PROBLEM_TYPE_PREFIX + code


class Problem(_Body):
    """An RFC 9457 problem detail (``application/problem+json``)."""

    type: str = Field(description="URI of the problem type, e.g. urn:erep:problem:infeasible")
    title: str
    status: int
    detail: str
    instance: str | None = Field(None, description="Path of the request that failed")
    errors: list[FieldError] | None = Field(None, description="Field errors, for invalid requests")
