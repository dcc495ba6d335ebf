"""The UAVs of each network as the station trusts them: enrolled, signed, fresh and bounded.

``Fleet`` takes what the ``PlanBus`` receives on Zenoh (liveliness tokens, telemetry, plan acks)
and lists a UAV (``GET /networks/{id}/uavs``) only while

- it is enrolled (its public key is in ``UavKeys``),
- its liveliness token is alive (a UAV that left, or landed depleted, is gone at once), and
- its latest telemetry, signed by its key, is at most ``stale_s`` old.

Telemetry and acks must be signed (``service.contract.signing``) by the enrolled key for their own
key expression and be newer than the last taken (``issued_ms``, as MAVLink 2 signing drops what is
not newer); anything else is counted by reason (``RejectedCounts``) and logged rarely and short
(``DropLog``). Nothing an unenrolled sender does grows the station's memory: at most
``max_per_network`` UAVs are tracked per network and rejections of unknown networks share one
counter once ``_MAX_NETWORKS`` networks are counted.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime

from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey
from pydantic import ValidationError

from service.contract import PlanAck, PlanRefusal, RejectedCounts, Telemetry, UavStatus
from service.contract.drops import DropLog
from service.contract.signing import SignatureError, SignedKind, verify

__all__ = ["MAX_MESSAGE_BYTES", "Fleet", "KeyLookup"]

log = logging.getLogger(__name__)

#: ``key(network_id, uav_id)``: the enrolled public key of a UAV, or None.
KeyLookup = Callable[[str, str], Ed25519PublicKey | None]

#: A telemetry or ack payload longer than this is malformed without being parsed.
MAX_MESSAGE_BYTES = 16 * 1024
#: Networks with their own rejection counters; beyond, one shared counter (``"*"``).
_MAX_NETWORKS = 1024


@dataclass
class _Uav:
    online_since: datetime
    token: bool = False
    telemetry: Telemetry | None = None
    telemetry_at: datetime | None = None
    telemetry_mono: float = 0.0
    last_issued_ms: int = 0
    last_ack_ms: int = 0
    acknowledged_version: int | None = None
    last_refusal: PlanRefusal | None = None


class Fleet:
    """Tracks the trusted UAVs of every network (see the module docstring). Thread-safe."""

    def __init__(
        self,
        keys: KeyLookup,
        *,
        max_per_network: int = 64,
        stale_s: float = 10.0,
    ) -> None:
        self._keys = keys
        self.max_per_network = max_per_network
        self.stale_s = stale_s
        self._lock = threading.Lock()
        self._uavs: dict[tuple[str, str], _Uav] = {}
        self._rejected: dict[str, Counter[str]] = {}
        self._drops = DropLog(log)

    # -- rejections ---------------------------------------------------------------------------

    def _reject(
        self, network_id: str, reason: str, key: str, payload: bytes, why: str = ""
    ) -> None:
        with self._lock:
            bucket = network_id if network_id in self._rejected else None
            if bucket is None:
                bucket = network_id if len(self._rejected) < _MAX_NETWORKS else "*"
                self._rejected.setdefault(bucket, Counter())
            self._rejected[bucket][reason] += 1
        self._drops.drop(reason, key, payload, why)

    def rejected(self, network_id: str) -> RejectedCounts:
        """What was refused for a network since the station started."""
        with self._lock:
            counts = dict(self._rejected.get(network_id, Counter()))
        return RejectedCounts.model_validate(counts)

    # -- inputs (Zenoh threads) -----------------------------------------------------------------

    def _entry(self, ids: tuple[str, str]) -> _Uav | None:
        """The tracked UAV ``ids`` (created if there is room); None, counted, when there is none.
        Called with the lock held."""
        uav = self._uavs.get(ids)
        if uav is not None:
            return uav
        if sum(1 for net, _ in self._uavs if net == ids[0]) >= self.max_per_network:
            return None
        uav = self._uavs[ids] = _Uav(online_since=datetime.now(UTC))
        return uav

    def on_token(self, ids: tuple[str, str], alive: bool, key: str) -> None:
        """A liveliness token appeared (``alive``) or went away."""
        if not alive:  # the entry stays (bounded: enrolled UAVs only) with what it last signed,
            with self._lock:  # so that its captured telemetry cannot be replayed as fresh
                gone = self._uavs.get(ids)
                if gone is not None:
                    gone.token = False
                    gone.telemetry = None
                    gone.telemetry_at = None
            if gone is not None:
                log.info("UAV %s of %r gone", ids[1], ids[0])
            return
        if self._keys(*ids) is None:
            self._reject(ids[0], "unenrolled", key, b"", "liveliness token")
            return
        with self._lock:
            uav = self._entry(ids)
            if uav is not None:
                uav.token = True
                uav.online_since = datetime.now(UTC)
        if uav is None:
            self._reject(ids[0], "over_limit", key, b"", "liveliness token")
        else:
            log.info("UAV %s of %r online", ids[1], ids[0])

    def _verified(
        self, ids: tuple[str, str], kind: SignedKind, key: str, payload: bytes, att: bytes | None
    ) -> int | None:
        """The issue time of a message signed by the UAV's enrolled key; None (counted) else."""
        public = self._keys(*ids)
        if public is None:
            self._reject(ids[0], "unenrolled", key, payload)
            return None
        if len(payload) > MAX_MESSAGE_BYTES:
            self._reject(ids[0], "malformed", key, payload, f"{len(payload)} bytes")
            return None
        try:
            header = verify(public, att, kind, key, payload)
        except SignatureError as exc:
            self._reject(ids[0], exc.counted_as, key, payload, str(exc))
            return None
        if header.uav_id != ids[1]:
            self._reject(ids[0], "forged", key, payload, "signed for another UAV")
            return None
        if not header.is_fresh(self.stale_s):
            self._reject(ids[0], "replayed", key, payload, "issued too long ago or in the future")
            return None
        return header.issued_ms

    def on_telemetry(
        self, ids: tuple[str, str], key: str, payload: bytes, attachment: bytes | None
    ) -> Telemetry | None:
        """A telemetry sample on ``key`` (``erep/<net>/uav/<uav>/telemetry``); the telemetry if
        it was taken (signed by the enrolled key, newer than the last, of a live UAV)."""
        issued = self._verified(ids, "telemetry", key, payload, attachment)
        if issued is None:
            return None
        try:
            telemetry = Telemetry.model_validate_json(payload)
        except ValidationError:
            self._reject(ids[0], "malformed", key, payload, "not a Telemetry")
            return None
        if (telemetry.network_id, telemetry.uav_id) != ids:
            self._reject(ids[0], "malformed", key, payload, "names another UAV")
            return None
        with self._lock:
            uav = self._uavs.get(ids)
            if uav is None:  # only the token makes it live
                return None
            if issued <= uav.last_issued_ms:
                replayed = True
            elif not uav.token:
                return None
            else:
                replayed = False
                uav.last_issued_ms = issued
                uav.telemetry = telemetry
                uav.telemetry_at = datetime.now(UTC)
                uav.telemetry_mono = time.monotonic()
        if replayed:
            self._reject(ids[0], "replayed", key, payload, "not newer than the last telemetry")
            return None
        return telemetry

    def on_ack(
        self, ids: tuple[str, str], key: str, payload: bytes, attachment: bytes | None
    ) -> None:
        """A plan acknowledgement on ``key`` (``erep/<net>/uav/<uav>/ack``)."""
        issued = self._verified(ids, "ack", key, payload, attachment)
        if issued is None:
            return
        try:
            ack = PlanAck.model_validate_json(payload)
        except ValidationError:
            self._reject(ids[0], "malformed", key, payload, "not a PlanAck")
            return
        if (ack.network_id, ack.uav_id) != ids:
            self._reject(ids[0], "malformed", key, payload, "names another UAV")
            return
        with self._lock:
            uav = self._uavs.get(ids)
            if uav is None:
                return
            if issued <= uav.last_ack_ms:
                replayed = True
            else:
                replayed = False
                uav.last_ack_ms = issued
                if ack.status == "accepted":
                    uav.acknowledged_version = max(uav.acknowledged_version or 0, ack.version)
                else:
                    uav.last_refusal = PlanRefusal(
                        version=ack.version, reason=ack.reason or "", at=datetime.now(UTC)
                    )
        if replayed:
            self._reject(ids[0], "replayed", key, payload, "not newer than the last ack")
        elif ack.status == "rejected":
            log.warning(
                "UAV %s of %r refused plan v%d: %s", ids[1], ids[0], ack.version, ack.reason
            )

    # -- outputs --------------------------------------------------------------------------------

    def uavs(self, network_id: str) -> list[UavStatus]:
        """The trusted live UAVs of a network, by id."""
        fresh_after = time.monotonic() - self.stale_s
        with self._lock:
            found = [
                UavStatus(
                    uav_id=uav_id,
                    network_id=net,
                    online_since=uav.online_since,
                    telemetry=uav.telemetry,
                    telemetry_received_at=uav.telemetry_at,
                    acknowledged_version=uav.acknowledged_version,
                    last_refusal=uav.last_refusal,
                )
                for (net, uav_id), uav in self._uavs.items()
                if net == network_id
                and uav.token
                and uav.telemetry is not None
                and uav.telemetry_mono >= fresh_after
                and self._keys(net, uav_id) is not None
            ]
        return sorted(found, key=lambda u: u.uav_id)

    def live_count(self) -> int:
        """UAVs holding a token and enrolled, all networks."""
        with self._lock:
            return sum(1 for uav in self._uavs.values() if uav.token)

    def clear(self) -> None:
        with self._lock:
            self._uavs.clear()
