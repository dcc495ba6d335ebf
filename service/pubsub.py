"""The station's Zenoh side: push stored plans, answer late joiners, track live UAVs.

``PlanBus`` owns one Zenoh session (by default the station is its own router, listening on
``tcp/127.0.0.1:7447``) and on it:

- publishes every stored plan on ``erep/<network_id>/plan`` as the JSON of ``GET /plans/{id}``
  (encoding ``application/json``), from a worker thread so that the request path never blocks,
  signed with the station's Ed25519 key (the signature is the Zenoh attachment, see
  ``service.contract.signing``: a plain subscriber still reads the JSON);
- declares a queryable on ``erep/*/plan`` answering the latest plan of the network asked for
  (from its cache of the last published plan per network, or the store's ``latest`` callable after
  a restart), so that a UAV that starts after the plan was posted gets it by querying on start;
  each answer is signed when it is sent, with a fresh issue time;
- follows the liveliness tokens ``erep/*/uav/*``, the telemetry ``erep/*/uav/*/telemetry`` and the
  plan acks ``erep/*/uav/*/ack`` and hands them to its ``Fleet`` (``service.fleet``), which keeps
  only what enrolled UAVs signed.

Zenoh calls the callbacks on its own threads; the shared state is guarded by one lock.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import zenoh
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
from pydantic import ValidationError

from service.contract import (
    ACKS_KEY,
    KEY_ROOT,
    PLANS_KEY,
    TELEMETRY_KEY,
    UAVS_KEY,
    BusStatus,
    RejectedCounts,
    StoredPlan,
    Telemetry,
    UavStatus,
    parse_uav_key,
    plan_key,
    uav_key,
)
from service.contract.acl import access_control
from service.contract.session import TlsFiles, ZenohMode, zenoh_config
from service.contract.signing import sign
from service.errors import BusConfigError, StoreUnavailableError
from service.fleet import Fleet

__all__ = [
    "LatestPlan",
    "Listener",
    "PlanBus",
    "ZenohMode",
    "ZenohSettings",
    "zenoh_config",
]

log = logging.getLogger(__name__)


#: A subscriber to what the bus sees: ``listener("plan", StoredPlan)`` for each plan published,
#: ``listener("telemetry", Telemetry)`` for each telemetry sample of a live UAV. Called on the
#: publishing request's thread or on Zenoh's; it must return quickly and never raise.
Listener = Callable[[str, StoredPlan | Telemetry], None]

#: The store's "latest plan of a network" lookup: ``latest(network_id) -> StoredPlan | None``.
LatestPlan = Callable[[str], StoredPlan | None]

#: Bound of the publish queue: a station that cannot publish does not grow without limit.
_QUEUE_SIZE = 1024
_STOP = object()


@dataclass(frozen=True, slots=True)
class _Latest:
    """A network's newest plan as the bus keeps it: its exact JSON bytes, not the model.

    A ``StoredPlan`` is hundreds of Python objects (its waypoints, candidates and FAPs); kept for
    every network, they made each full garbage collection of the station walk them all and
    stall the event loop (about 130 ms with 600 networks). Bytes are one object, and they are
    what a reply sends anyway.
    """

    network_id: str
    version: int
    payload: bytes


class ZenohSettings(Protocol):
    """The Zenoh fields of the service's ``Settings`` (``EREP_ZENOH_*``)."""

    @property
    def zenoh_mode(self) -> ZenohMode: ...
    @property
    def zenoh_listen(self) -> list[str]: ...
    @property
    def zenoh_connect(self) -> list[str]: ...
    @property
    def zenoh_config_file(self) -> Path | None: ...
    @property
    def zenoh_tls_cert(self) -> Path | None: ...
    @property
    def zenoh_tls_key(self) -> Path | None: ...
    @property
    def zenoh_tls_ca(self) -> Path | None: ...
    @property
    def zenoh_acl_uavs(self) -> list[str] | None: ...


def _config_value(config: zenoh.Config, key: str) -> Any:
    try:
        return json.loads(config.get_json(key))
    except (zenoh.ZError, ValueError):
        return None


def _endpoints(value: Any, mode: str) -> list[str]:
    """Endpoints of a config entry: a list, or a per-mode dict (Zenoh's defaults)."""
    if isinstance(value, dict):
        value = value.get(mode, [])
    return [str(v) for v in value] if isinstance(value, list) else []


class PlanBus:
    """One Zenoh session of the station: plan push, late-joiner queryable and UAV tracking."""

    def __init__(
        self,
        config: zenoh.Config,
        *,
        latest: LatestPlan | None = None,
        signer: Ed25519PrivateKey | None = None,
        fleet: Fleet | None = None,
    ) -> None:
        """A bus on ``config`` (see ``zenoh_config``); ``latest`` answers late joiners,
        ``signer`` signs every plan sent (None: unsigned, for tests of the transport only),
        ``fleet`` keeps the trusted UAVs (default: none enrolled, so none is listed)."""
        self._config = config
        self._signer = signer
        self.fleet = fleet if fleet is not None else Fleet(lambda _net, _uav: None)
        self._mode = _config_value(config, "mode") or "peer"
        self._listen = _endpoints(_config_value(config, "listen/endpoints"), self._mode)
        self._connect = _endpoints(_config_value(config, "connect/endpoints"), self._mode)
        self._latest = latest
        self._lock = threading.Lock()
        self._cache: dict[str, _Latest] = {}
        self._session: zenoh.Session | None = None
        self._handles: list[Any] = []
        self._queue: queue.Queue[object] = queue.Queue(maxsize=_QUEUE_SIZE)
        self._worker: threading.Thread | None = None
        self._published = 0
        self._failed = 0
        self._last_error: str | None = None
        self._config_error: str | None = None
        self._listeners: list[Listener] = []

    @classmethod
    def from_settings(
        cls,
        settings: ZenohSettings,
        latest: LatestPlan | None = None,
        *,
        signer: Ed25519PrivateKey | None = None,
        fleet: Fleet | None = None,
    ) -> PlanBus:
        """A bus configured by the service's settings; ``latest`` answers late joiners.

        Never raises: a config file that cannot be read makes ``start`` raise instead, so that the
        station can report it (``/readyz``) and go on storing plans.
        """
        try:
            tls = None
            if settings.zenoh_tls_cert is not None:
                tls = TlsFiles(
                    settings.zenoh_tls_cert, settings.zenoh_tls_key, settings.zenoh_tls_ca
                )
            acl = None
            if settings.zenoh_acl_uavs is not None:
                acl = access_control(settings.zenoh_acl_uavs)
            conf = zenoh_config(
                settings.zenoh_mode,
                list(settings.zenoh_listen),
                list(settings.zenoh_connect),
                settings.zenoh_config_file,
                tls=tls,
                access_control=acl,
            )
        except zenoh.ZError as exc:
            bus = cls(zenoh.Config(), latest=latest, signer=signer, fleet=fleet)
            bus._config_error = f"zenoh config file {settings.zenoh_config_file}: {exc}"
            return bus
        return cls(conf, latest=latest, signer=signer, fleet=fleet)

    def add_listener(self, listener: Listener) -> None:
        """Call ``listener`` with each plan published and each telemetry received."""
        self._listeners.append(listener)

    def remove_listener(self, listener: Listener) -> None:
        """Stop calling ``listener`` (no error if it was not added)."""
        if listener in self._listeners:
            self._listeners.remove(listener)

    def _notify(self, kind: str, message: StoredPlan | Telemetry) -> None:
        for listener in list(self._listeners):
            try:
                listener(kind, message)
            except Exception:  # a listener's bug must not stop the bus
                log.exception("bus listener %r failed on %s", listener, kind)

    def set_latest(self, latest: LatestPlan | None) -> None:
        """Set the store lookup used to answer late joiners when the cache has no newer plan."""
        self._latest = latest

    # -- life cycle ---------------------------------------------------------------------------

    def check_config(self) -> None:
        """``BusConfigError`` when the settings' config file could not be read (then the bus's
        config, and so ``listen``, are Zenoh's defaults, not the file's)."""
        if self._config_error is not None:
            raise BusConfigError(self._config_error)

    def start(self) -> None:
        """Open the session and declare the queryable and the UAV subscribers.

        Raises ``zenoh.ZError`` when the session cannot open (an endpoint already in use, say),
        ``BusConfigError`` when the settings' config file could not be read.
        """
        if self._session is not None:
            return
        self.check_config()
        session = zenoh.open(self._config)
        try:
            liveliness = session.liveliness()
            self._handles = [
                session.declare_queryable(PLANS_KEY, self._on_query),
                liveliness.declare_subscriber(UAVS_KEY, self._on_liveliness, history=True),
                session.declare_subscriber(TELEMETRY_KEY, self._on_telemetry),
                session.declare_subscriber(ACKS_KEY, self._on_ack),
            ]
        except zenoh.ZError:
            session.close()  # type: ignore[no-untyped-call]
            raise
        self._session = session
        self._worker = threading.Thread(
            target=self._publish_loop, args=(session,), name="erep-plan-bus", daemon=True
        )
        self._worker.start()
        log.info(
            "zenoh %s session %s open, listen=%s connect=%s",
            self._mode,
            session.zid(),
            self._listen,
            self._connect,
        )

    def close(self) -> None:
        """Flush pending plans (bounded wait), undeclare everything and close the session."""
        session, self._session = self._session, None
        if session is None:
            return
        if self._worker is not None:
            try:
                self._queue.put(_STOP, timeout=1.0)
            except queue.Full:
                log.warning("plan bus queue full at close; pending plans dropped")
            self._worker.join(timeout=2.0)
            self._worker = None
        for handle in reversed(self._handles):
            try:
                handle.undeclare()
            except zenoh.ZError as exc:
                log.debug("undeclare failed at close: %s", exc)
        self._handles = []
        try:
            session.close()  # type: ignore[no-untyped-call]
        except zenoh.ZError as exc:
            log.warning("zenoh session close failed: %s", exc)
        self.fleet.clear()
        log.info("zenoh session closed")

    def __enter__(self) -> PlanBus:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    @property
    def listen(self) -> list[str]:
        """The endpoints the session listens on (from its config)."""
        return list(self._listen)

    @property
    def session(self) -> zenoh.Session | None:
        """The open session, or None before ``start`` and after ``close``."""
        return self._session

    # -- plans --------------------------------------------------------------------------------

    def publish(self, stored: StoredPlan, payload: str | None = None) -> None:
        """Push a stored plan to the network's UAVs; returns at once and never raises.

        The plan becomes the network's latest for late joiners right away (unless a newer version
        is already known); the put itself happens on the bus's worker thread. ``payload``, the
        plan's JSON when the caller already has it, is sent as it is.
        """
        try:
            data = (payload if payload is not None else stored.model_dump_json()).encode()
            with self._lock:
                known = self._cache.get(stored.network_id)
                if known is None or stored.version >= known.version:
                    self._cache[stored.network_id] = _Latest(
                        stored.network_id, stored.version, data
                    )
            self._notify("plan", stored)
            if self._session is None:
                log.warning(
                    "plan %s v%d of %r not pushed: the zenoh session is not open",
                    stored.plan_id,
                    stored.version,
                    stored.network_id,
                )
                return
            self._queue.put_nowait((stored, data))
        except queue.Full:
            self._count_failure("publish queue full")
            log.error(
                "plan %s v%d of %r dropped: publish queue full",
                stored.plan_id,
                stored.version,
                stored.network_id,
            )

    def _publish_loop(self, session: zenoh.Session) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            assert isinstance(item, tuple)
            item, data = item  # the bytes the cache holds too: signed and sent as they are
            key = plan_key(item.network_id)
            try:
                session.put(
                    key,
                    data,
                    encoding=zenoh.Encoding.APPLICATION_JSON,
                    congestion_control=zenoh.CongestionControl.BLOCK,
                    attachment=self._signature(item, key, data),
                )
                with self._lock:
                    self._published += 1
                log.info("pushed plan %s v%d on %s", item.plan_id, item.version, key)
            except zenoh.ZError as exc:
                self._count_failure(str(exc))
                log.error(
                    "push of plan %s v%d on %s failed: %s", item.plan_id, item.version, key, exc
                )

    def _signature(self, plan: StoredPlan | _Latest, key: str, data: bytes) -> bytes | None:
        """The attachment signing ``data`` (the plan's JSON) on ``key``, issued now."""
        if self._signer is None:
            return None
        return sign(
            self._signer, "plan", key, data, network_id=plan.network_id, version=plan.version
        )

    def _count_failure(self, error: str) -> None:
        with self._lock:
            self._failed += 1
            self._last_error = error

    def latest_plan(self, network_id: str) -> StoredPlan | None:
        """The newest plan of a network known to the bus (cache) or to the store."""
        latest = self._latest_sent(network_id)
        return None if latest is None else StoredPlan.model_validate_json(latest.payload)

    def _latest_sent(self, network_id: str) -> _Latest | None:
        """The newest plan of a network, as the bytes to send: the store's, or the cache's when
        it is newer or the store cannot answer."""
        with self._lock:
            cached = self._cache.get(network_id)
        stored: StoredPlan | None = None
        if self._latest is not None:
            try:
                stored = self._latest(network_id)
            except (StoreUnavailableError, ValidationError):  # answer from the cache, log it
                log.exception("latest plan of %r: store lookup failed", network_id)
        if stored is None or (cached is not None and cached.version >= stored.version):
            return cached
        return _Latest(stored.network_id, stored.version, stored.model_dump_json().encode())

    def _on_query(self, query: zenoh.Query) -> None:
        key = str(query.key_expr)
        parts = key.split("/")
        try:
            if (
                len(parts) == 3
                and parts[0] == KEY_ROOT
                and parts[2] == "plan"
                and ("*" not in parts[1] and "$" not in parts[1])
            ):
                found = self._latest_sent(parts[1])
                plans = [found] if found is not None else []
            else:  # a wildcard query: answer what the cache holds
                with self._lock:
                    plans = [
                        p
                        for p in self._cache.values()
                        if query.key_expr.intersects(plan_key(p.network_id))
                    ]
            for plan in plans:
                reply_key = plan_key(plan.network_id)
                data = plan.payload
                query.reply(
                    reply_key,
                    data,
                    encoding=zenoh.Encoding.APPLICATION_JSON,
                    attachment=self._signature(plan, reply_key, data),
                )
        except zenoh.ZError as exc:
            log.warning("reply to query %s failed: %s", key, exc)
        finally:
            query.drop()  # type: ignore[no-untyped-call]

    # -- UAVs ---------------------------------------------------------------------------------

    def recheck_token(self, network_id: str, uav_id: str) -> None:
        """Ask the network whether the UAV's liveliness token is alive, and take it if so.

        For a UAV enrolled while it already flies: its token reached the station before its key
        did, was refused as unenrolled and, being declared once, would never come again. Called
        on enrolment; returns at once (the answers arrive on Zenoh's threads), never raises.
        """
        session = self._session
        if session is None:
            return

        def on_reply(reply: zenoh.Reply) -> None:
            sample = reply.ok
            if sample is not None:
                self._on_liveliness(sample)

        try:
            session.liveliness().get(uav_key(network_id, uav_id), handler=on_reply, timeout=5.0)
        except zenoh.ZError as exc:
            log.warning("liveliness query for UAV %s of %r failed: %s", uav_id, network_id, exc)

    def _on_liveliness(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        ids = parse_uav_key(key)
        if ids is not None:
            self.fleet.on_token(ids, sample.kind == zenoh.SampleKind.PUT, key)

    @staticmethod
    def _attachment(sample: zenoh.Sample) -> bytes | None:
        attachment = sample.attachment
        return None if attachment is None else attachment.to_bytes()

    def _on_telemetry(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        ids = parse_uav_key(key)
        if ids is None:
            return
        taken = self.fleet.on_telemetry(
            ids, key, sample.payload.to_bytes(), self._attachment(sample)
        )
        if taken is not None:
            self._notify("telemetry", taken)

    def _on_ack(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        ids = parse_uav_key(key)
        if ids is not None:
            self.fleet.on_ack(ids, key, sample.payload.to_bytes(), self._attachment(sample))

    def uavs(self, network_id: str) -> list[UavStatus]:
        """The trusted live UAVs of a network (``Fleet.uavs``), sorted by id."""
        return self.fleet.uavs(network_id)

    def rejected(self, network_id: str) -> RejectedCounts:
        """What the station refused of a network's UAV messages (``Fleet.rejected``)."""
        return self.fleet.rejected(network_id)

    # -- health -------------------------------------------------------------------------------

    def status(self) -> BusStatus:
        """What ``/readyz`` reports about the Zenoh session."""
        session = self._session
        if session is None or session.is_closed():
            return BusStatus(ok=False, mode=self._mode, session="closed")
        info = session.info
        live = self.fleet.live_count()
        with self._lock:
            networks = len(self._cache)
        return BusStatus(
            ok=True,
            mode=self._mode,
            session="open",
            zid=str(session.zid()),
            listen=self._listen,
            connect=self._connect,
            routers=len(info.routers_zid()),
            peers=len(info.peers_zid()),
            live_uavs=live,
            networks_cached=networks,
            plans_published=self._published,
            publish_failures=self._failed,
            last_error=self._last_error,
        )
