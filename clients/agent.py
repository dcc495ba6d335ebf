"""A simulated relay UAV on Zenoh: takes the station's plans, flies them, reports telemetry.

On start the agent opens a Zenoh session (client mode, connecting to the station's router by
default; while no router answers it retries every ``connect_retry_s``), declares its liveliness
token ``erep/<network>/uav/<uav>``, subscribes to ``erep/<network>/plan`` and queries that key for
the latest stored plan (again every second while it has none, and every ``resync_s`` after, so that
a missed push is caught up). Plans arrive on Zenoh threads and are handed to the flying loop through
a queue; the loop advances the ``FlightSim`` by the wall time elapsed times ``speedup`` and
publishes telemetry on ``erep/<network>/uav/<uav>/telemetry`` at ``telemetry_hz`` and right after
each new plan.

Trust (``service.contract.signing``): every plan must carry the station's Ed25519 signature (the
Zenoh attachment) over its exact bytes, its network, its version and its issue time. The agent
drops, counts (``drops``) and logs rarely and short (``DropLog``) anything unsigned, forged or
altered, for another network, issued more than ``max_plan_age_s`` ago (a replay), or whose version
is not newer than the one it flies. Only verified plans move the version it holds, so a forged
plan can never lock it out. A verified plan is then checked before it is flown (``plan_problem``:
finite numbers, positive speeds, waypoints within ``geofence_m`` of the network's first plan) and
acknowledged, signed with the agent's own key, on ``erep/<network>/uav/<uav>/ack``: ``accepted``,
or ``rejected`` with the reason (the UAV then flies on the plan it had, as MAVLink's mission
protocol never half-loads a mission). Telemetry is signed with the same key. Without a station key
the agent only runs when told ``insecure``. ``stop`` (set by SIGINT/SIGTERM in ``main``) ends the
loop; the token and the session are closed on the way out.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import zenoh
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey
from pydantic import ValidationError

from clients.sim import DEFAULT_STEP_S, FlightSim
from erep_engine.checks import non_finite_fields
from erep_engine.propulsion import propulsion_power
from erep_engine.schema import Wind
from service.contract import (
    DEFAULT_ZENOH_ENDPOINT,
    AckStatus,
    AgentMode,
    PlanAck,
    StoredPlan,
    ack_key,
    plan_key,
    telemetry_key,
    uav_key,
)
from service.contract.drops import DropLog
from service.contract.session import TlsFiles, ZenohMode, zenoh_config
from service.contract.signing import SignatureError, SignedKind, now_ms, sign, verify

__all__ = ["MAX_PLAN_BYTES", "MAX_SPEED_MPS", "Agent", "AgentSettings", "agent_zenoh_config"]

log = logging.getLogger(__name__)

#: Longest wait between two attempts to reach a router that does not answer [s].
MAX_CONNECT_RETRY_S = 5.0

#: Called on the flying thread each time a new plan version is taken (tests, benchmarks).
PlanHook = Callable[[StoredPlan], None]

#: A plan payload longer than this is dropped unread [bytes].
MAX_PLAN_BYTES = 4 << 20
#: A plan asking for more speed than this is refused [m/s] (multirotors fly well below).
MAX_SPEED_MPS = 100.0
#: Most waypoints a flown plan may have.
MAX_WAYPOINTS = 10_000


@dataclass(frozen=True)
class AgentSettings:
    """What one agent is and how it flies."""

    network_id: str
    uav_id: str
    mode: AgentMode = "erep"
    speedup: float = 50.0
    battery_wh: float | None = None
    telemetry_hz: float = 2.0
    #: How long one start-up query for the latest plan waits for the station [s].
    query_timeout_s: float = 1.0
    #: Re-query the latest plan this often once one is held [s], to catch a missed push.
    resync_s: float = 10.0
    #: While no router answers, retry opening the session this often [s].
    connect_retry_s: float = 0.5
    connect: list[str] = field(default_factory=lambda: [DEFAULT_ZENOH_ENDPOINT])
    #: The wind flown in; None: the plan's (still air when it gives none).
    wind: Wind | None = None
    #: Time step of the flight simulation [s] of simulated time.
    step_s: float = DEFAULT_STEP_S
    #: The station's plan-signing public key (``GET /station/key``); None only with ``insecure``.
    station_key: Ed25519PublicKey | None = None
    #: Fly unsigned plans: anyone on the Zenoh network can then steer this UAV.
    insecure: bool = False
    #: This UAV's own key: signs its telemetry and acks (None: unsigned, the station ignores it).
    key: Ed25519PrivateKey | None = None
    #: Refuse a plan with a waypoint farther than this from the network's first plan [m].
    geofence_m: float = 1000.0
    #: A signed plan issued longer ago than this is a replay [s] (the station signs each push
    #: and each query answer when it sends it).
    max_plan_age_s: float = 300.0

    def __post_init__(self) -> None:
        if not self.geofence_m > 0:
            raise ValueError(f"geofence_m {self.geofence_m} must be > 0")
        if not self.speedup > 0:
            raise ValueError(f"speedup {self.speedup} must be > 0")
        if not self.telemetry_hz > 0:
            raise ValueError(f"telemetry_hz {self.telemetry_hz} must be > 0")
        if not 0 < self.step_s <= 10:
            raise ValueError(f"step_s {self.step_s} must be > 0 and at most 10 s")
        if self.battery_wh is not None and not self.battery_wh > 0:
            raise ValueError(f"battery_wh {self.battery_wh} must be > 0")
        if self.station_key is None and not self.insecure:
            raise ValueError(
                "no station key: give the station's plan-signing key (GET /station/key), or "
                "say insecure to fly plans anyone on the network can forge"
            )


def agent_zenoh_config(
    connect: list[str],
    *,
    mode: ZenohMode = "client",
    multicast_scouting: bool = False,
    tls: TlsFiles | None = None,
) -> zenoh.Config:
    """Client-mode config connecting to the given endpoints, multicast scouting off; ``tls``:
    the CA of the station's certificate and this UAV's own certificate (mutual TLS)."""
    return zenoh_config(mode, connect=connect, multicast_scouting=multicast_scouting, tls=tls)


class Agent:
    """One simulated UAV; ``run(stop)`` flies until ``stop`` is set or ``duration_s`` passes."""

    def __init__(
        self,
        conf: zenoh.Config,
        settings: AgentSettings,
        *,
        on_plan: PlanHook | None = None,
    ) -> None:
        self.conf = conf
        self.settings = settings
        battery_j = settings.battery_wh * 3600.0 if settings.battery_wh else None
        self.sim = FlightSim(
            settings.mode, battery_j=battery_j, wind=settings.wind, step_s=settings.step_s
        )
        self._inbox: queue.Queue[tuple[bytes, bytes | None]] = queue.Queue(maxsize=256)
        self._on_plan = on_plan
        #: Plans dropped unflown, by reason: unsigned, forged, malformed, other-network,
        #: replayed, not-newer (a repeat of the plan flown is not a drop: see ``repeated``).
        self.drops = DropLog(log)
        #: Re-sent copies of the plan flown (the resync query), taken as no news.
        self.repeated = 0
        self._anchor: tuple[float, float, float] | None = None
        self._refused_plan: object = None
        self._ack_publisher: zenoh.Publisher | None = None
        #: Plan payloads received by the subscription (pushes), as opposed to query replies.
        self.pushed = 0
        self._token: zenoh.LivelinessToken | None = None
        self._linked = True

    # -- Zenoh callbacks (Zenoh threads) -------------------------------------------------------

    @property
    def malformed(self) -> int:
        """Plans dropped as not a plan of this network (malformed or another network's)."""
        counts = self.drops.counts
        return counts.get("malformed", 0) + counts.get("other-network", 0)

    @property
    def refused(self) -> int:
        """Verified plans refused as unsafe (``plan_problem``, or the simulator could not fly
        them), each acknowledged as rejected."""
        return self.drops.counts.get("unsafe", 0)

    @property
    def ignored(self) -> int:
        """Signed plans not newer than the one flown (replays, older versions)."""
        counts = self.drops.counts
        return counts.get("replayed", 0) + counts.get("not-newer", 0)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self.pushed += 1
        self._offer(sample.payload.to_bytes(), sample.attachment)

    def _on_reply(self, reply: zenoh.Reply) -> None:
        ok = reply.ok
        if ok is not None:
            self._offer(ok.payload.to_bytes(), ok.attachment)
        else:
            log.debug("plan query error reply")

    def _offer(self, payload: bytes, attachment: zenoh.ZBytes | None) -> None:
        if len(payload) > MAX_PLAN_BYTES:  # not even queued
            self.drops.drop("malformed", plan_key(self.settings.network_id), payload, "too large")
            return
        try:
            self._inbox.put_nowait((payload, None if attachment is None else attachment.to_bytes()))
        except queue.Full:
            self.drops.drop("inbox-full", plan_key(self.settings.network_id), b"")

    # -- plans (flying thread) -----------------------------------------------------------------

    def _take(self, payload: bytes, attachment: bytes | None = None) -> bool:
        """Apply a received plan if it is verified, newer and safe; True if applied."""
        s = self.settings
        key = plan_key(s.network_id)
        header = None
        if s.station_key is not None:
            try:
                header = verify(s.station_key, attachment, "plan", key, payload)
            except SignatureError as exc:
                self.drops.drop(exc.counted_as, key, payload, str(exc))
                return False
        try:
            plan = StoredPlan.model_validate_json(payload)
        except ValidationError as exc:
            first = exc.errors(include_url=False, include_input=False)[:1]
            self.drops.drop("malformed", key, payload, str(first))
            return False
        if plan.network_id != s.network_id:
            self.drops.drop("other-network", key, payload, f"network {plan.network_id!r}")
            return False
        if header is not None:
            if header.version != plan.version:
                self.drops.drop("forged", key, payload, "signed for another version")
                return False
            now = now_ms()
            if not header.is_fresh(s.max_plan_age_s, now):
                age_s = (now - header.issued_ms) / 1000
                self.drops.drop("replayed", key, payload, f"issued {age_s:.0f} s ago")
                return False
        held = self.sim.plan
        if held is not None and plan.version <= held.version:
            if plan.plan_id == held.plan_id:
                self.repeated += 1  # the resync query's answer: the plan flown
                return False
            reason = "not-newer" if plan.version == held.version else "replayed"
            self.drops.drop(reason, key, payload, f"v{plan.version}, v{held.version} is flown")
            return False
        problem = self.plan_problem(plan)
        if problem is not None:
            if self._refused_plan != plan.plan_id:  # refused (and acked) once per plan
                self._refused_plan = plan.plan_id
                self.drops.drop("unsafe", key, payload, problem)
                self._ack(plan, "rejected", problem)
            return False
        try:
            applied = self.sim.apply(plan)
        except (ArithmeticError, ValueError) as exc:  # a case plan_problem missed: refuse it
            self.drops.drop("unsafe", key, payload, f"the simulator failed: {exc!r}")
            self._ack(plan, "rejected", f"the flight simulator cannot fly it: {exc!r}"[:300])
            return False
        if not applied:
            return False
        if self._anchor is None:
            self._anchor = (plan.gwp_position.x, plan.gwp_position.y, plan.gwp_position.z)
        log.info(
            "%s/%s took plan v%d (%s, %.1f m loop at %.3f m/s, predicted gain %.3f %%)",
            plan.network_id,
            s.uav_id,
            plan.version,
            plan.trajectory.kind,
            plan.trajectory.length_m,
            plan.speed_mps,
            plan.endurance_gain_pct,
        )
        self._ack(plan, "accepted", None)
        if self._on_plan is not None:
            self._on_plan(plan)
        return True

    def plan_problem(self, plan: StoredPlan) -> str | None:
        """Why a verified plan must not be flown, or None: every number finite, a positive cruise
        speed (0 for a plan that hovers), waypoint speeds in [0, MAX_SPEED_MPS] (0 is a stop; a
        leg between two stops is flown rest to rest at its leg_speed_mps, or the cruise speed),
        leg speeds in (0, MAX_SPEED_MPS], hovers >= 0, a battery > 0, finite propulsion powers,
        and every point within ``geofence_m`` of the network's first plan."""
        bad = non_finite_fields(plan.model_dump())
        if bad:
            return f"{'.'.join(map(str, bad[0]))} is not a finite number"
        speed = plan.speed_mps
        hovers = plan.trajectory.kind == "hover" and speed == 0  # a plan that hovers at Pc
        if not (hovers or 0 < speed <= MAX_SPEED_MPS):
            return f"speed_mps {speed} is not within (0, {MAX_SPEED_MPS:g}] m/s"
        waypoints = plan.trajectory.waypoints
        if not 1 <= len(waypoints) <= MAX_WAYPOINTS:
            return f"{len(waypoints)} waypoints; 1 to {MAX_WAYPOINTS} are flown"
        for i, w in enumerate(waypoints):
            if w.hover_s < 0:
                return f"waypoint {i} hovers {w.hover_s} s; hover_s >= 0 is flown"
            if not 0 <= w.speed_mps <= MAX_SPEED_MPS:
                return f"waypoint {i} speed_mps {w.speed_mps} is not within [0, {MAX_SPEED_MPS:g}]"
            leg = w.leg_speed_mps
            if leg is not None and not 0 < leg <= MAX_SPEED_MPS:
                return f"waypoint {i} leg_speed_mps {leg} is not within (0, {MAX_SPEED_MPS:g}]"
        if not plan.battery_wh > 0:
            return f"battery_wh {plan.battery_wh} is not > 0"
        try:
            powers = (propulsion_power(0.0, plan.uav), propulsion_power(speed, plan.uav))
        except (ArithmeticError, ValueError) as exc:
            return f"the propulsion power cannot be computed: {exc!r}"
        if not all(math.isfinite(p) and p > 0 for p in powers):
            return f"propulsion powers {powers} W are not finite and > 0"
        anchor = self._anchor or (plan.gwp_position.x, plan.gwp_position.y, plan.gwp_position.z)
        points = [(w.x, w.y, w.z) for w in waypoints]
        points.append((plan.gwp_position.x, plan.gwp_position.y, plan.gwp_position.z))
        for point in points:
            if point[2] < 0:
                return f"a waypoint at altitude {point[2]} m is below the ground"
            far = math.dist(point, anchor)
            if far > self.settings.geofence_m:
                return (
                    f"a waypoint {far:.0f} m from the network's first plan, beyond the "
                    f"{self.settings.geofence_m:g} m geofence"
                )
        return None

    def _ack(self, plan: StoredPlan, status: AckStatus, reason: str | None) -> None:
        """Put the signed acknowledgement of a verified plan (accepted, or rejected and why)."""
        publisher = self._ack_publisher
        if publisher is None:
            return
        s = self.settings
        ack = PlanAck(
            network_id=s.network_id,
            uav_id=s.uav_id,
            version=plan.version,
            plan_id=plan.plan_id,
            status=status,
            reason=None if reason is None else reason[:300],
        )
        data = ack.model_dump_json().encode()
        try:
            publisher.put(
                data, attachment=self._signature("ack", ack_key(s.network_id, s.uav_id), data)
            )
        except zenoh.ZError as exc:
            log.warning("plan ack not published: %s", exc)

    def _signature(self, kind: SignedKind, key: str, data: bytes) -> bytes | None:
        """The attachment signing ``data`` on ``key`` with this UAV's key (None: no key)."""
        s = self.settings
        if s.key is None:
            return None
        return sign(s.key, kind, key, data, network_id=s.network_id, uav_id=s.uav_id)

    # -- the flying loop -----------------------------------------------------------------------

    def run(self, stop: threading.Event, duration_s: float | None = None) -> int:
        """Fly until ``stop`` is set (or ``duration_s`` wall seconds); returns an exit code."""
        s = self.settings
        started = time.monotonic()
        session: zenoh.Session | None = None
        retry_s = s.connect_retry_s
        attempts = 0
        while session is None:
            try:
                session = zenoh.open(self.conf)
            except zenoh.ZError as exc:  # no router there (yet): try again until stopped
                attempts += 1
                left = None if duration_s is None else duration_s - (time.monotonic() - started)
                if left is not None and left <= 0:
                    log.error("no zenoh router reachable at %s: %s", s.connect, exc)
                    return 1
                # warned once; then quietly, backing off to MAX_CONNECT_RETRY_S between tries
                log.log(
                    logging.WARNING if attempts == 1 else logging.DEBUG,
                    "no zenoh router at %s yet (%s); retrying, backing off up to %.0f s",
                    s.connect,
                    str(exc).split("!")[0],
                    MAX_CONNECT_RETRY_S,
                )
                if stop.wait(retry_s if left is None else min(left, retry_s)):
                    return 0
                retry_s = min(2 * retry_s, MAX_CONNECT_RETRY_S)
        log.info(
            "%s/%s connected to %s after %d failed attempts",
            s.network_id,
            s.uav_id,
            s.connect,
            attempts,
        )
        if duration_s is not None:
            duration_s = max(duration_s - (time.monotonic() - started), 0.0)
        try:
            return self._fly(session, stop, duration_s)
        except zenoh.ZError as exc:
            log.error("%s/%s: zenoh failed: %s", s.network_id, s.uav_id, exc)
            return 1
        finally:
            session.close()  # type: ignore[no-untyped-call]
            log.info("%s/%s: zenoh session closed", s.network_id, s.uav_id)

    def _fly(self, session: zenoh.Session, stop: threading.Event, duration_s: float | None) -> int:
        s = self.settings
        key = plan_key(s.network_id)
        # subscriber first: once the station sees the token, the subscription is in place too
        # (declarations travel in order on the one link to the router)
        subscriber = session.declare_subscriber(key, self._on_sample)
        publisher = session.declare_publisher(
            telemetry_key(s.network_id, s.uav_id), encoding=zenoh.Encoding.APPLICATION_JSON
        )
        self._ack_publisher = session.declare_publisher(
            ack_key(s.network_id, s.uav_id), encoding=zenoh.Encoding.APPLICATION_JSON
        )
        self._token = session.liveliness().declare_token(uav_key(s.network_id, s.uav_id))
        log.info("%s/%s (%s) up: subscribed to %s", s.network_id, s.uav_id, s.mode, key)
        try:
            return self._loop(session, publisher, stop, duration_s)
        finally:
            self._leave()
            ack_publisher, self._ack_publisher = self._ack_publisher, None
            ack_publisher.undeclare()  # type: ignore[no-untyped-call]
            publisher.undeclare()  # type: ignore[no-untyped-call]
            subscriber.undeclare()  # type: ignore[no-untyped-call]

    def _leave(self) -> None:
        """Undeclare the liveliness token: the station no longer lists this UAV."""
        token, self._token = self._token, None
        if token is not None:
            token.undeclare()  # type: ignore[no-untyped-call]

    def _watch_router(self, session: zenoh.Session) -> None:
        """Log when the link to the router is lost, and when it is back (once each)."""
        try:
            linked = bool(session.info.routers_zid() or session.info.peers_zid())
        except zenoh.ZError:
            linked = False
        if linked != self._linked:
            s = self.settings
            if linked:
                log.info("%s/%s: router reachable again at %s", s.network_id, s.uav_id, s.connect)
            else:
                log.warning("%s/%s: lost the router at %s", s.network_id, s.uav_id, s.connect)
            self._linked = linked

    def _query(self, session: zenoh.Session) -> None:
        try:
            session.get(
                plan_key(self.settings.network_id),
                self._on_reply,
                timeout=self.settings.query_timeout_s,
                # every reply, each verified: with Zenoh's default consolidation a rogue
                # queryable's reply on the same key could hide the station's
                consolidation=zenoh.ConsolidationMode.NONE,
            )
        except zenoh.ZError as exc:
            log.warning("query of the latest plan failed: %s", exc)

    def _loop(
        self,
        session: zenoh.Session,
        publisher: zenoh.Publisher,
        stop: threading.Event,
        duration_s: float | None,
    ) -> int:
        s = self.settings
        period = 1.0 / s.telemetry_hz
        started = last = time.monotonic()
        next_report = next_watch = started
        next_query = started
        while not stop.is_set():
            now = time.monotonic()
            if duration_s is not None and now - started >= duration_s:
                break
            if now >= next_query:
                self._query(session)
                next_query = now + (1.0 if self.sim.plan is None else s.resync_s)
            timeout = max(0.0, min(next_report, next_query) - now)
            try:
                item: tuple[bytes, bytes | None] | None = self._inbox.get(
                    timeout=min(timeout, 0.25)
                )
            except queue.Empty:
                item = None
            now = time.monotonic()
            self.sim.advance((now - last) * s.speedup)
            last = now
            report = now >= next_report
            if item is not None and self._take(*item):
                report = True
            if report:
                self._publish(publisher)
                next_report = now + period
            if now >= next_watch:
                self._watch_router(session)
                next_watch = now + 1.0
            if self.sim.phase == "depleted" and self._token is not None:
                self._publish(publisher)
                log.warning(
                    "%s/%s: battery depleted after %.0f s of simulated flight (%d loops): "
                    "landed, leaving the network",
                    s.network_id,
                    s.uav_id,
                    self.sim.sim_time_s,
                    self.sim.loops_completed,
                )
                self._leave()
        self._publish(publisher)
        return 0

    def _publish(self, publisher: zenoh.Publisher) -> None:
        s = self.settings
        telemetry = self.sim.telemetry(s.network_id, s.uav_id)
        data = telemetry.model_dump_json().encode()
        key = telemetry_key(s.network_id, s.uav_id)
        try:
            publisher.put(data, attachment=self._signature("telemetry", key, data))
        except zenoh.ZError as exc:
            log.warning("telemetry not published: %s", exc)
