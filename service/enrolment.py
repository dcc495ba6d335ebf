"""Enrolled UAVs: the Ed25519 public key of each UAV whose signed telemetry and acks are taken.

One table, ``uav_keys(network_id, uav_id, public_key, enrolled_at)``, in the station's SQLite file
(its own connection; created if missing), and an in-memory copy that the Zenoh callbacks read
without touching SQLite. ``PUT /networks/{network_id}/uavs/{uav_id}/key`` enrols (or re-keys) a UAV,
``DELETE`` revokes it; at most ``max_per_network`` are enrolled per network.
"""

from __future__ import annotations

import logging
import sqlite3
import threading
from datetime import UTC, datetime
from pathlib import Path

from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey

from service.contract import EnrolledUav
from service.contract.signing import fingerprint, parse_public_key
from service.errors import StoreUnavailableError, TooManyUavsError

__all__ = ["UavKeys"]

log = logging.getLogger(__name__)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS uav_keys (
    network_id  TEXT NOT NULL,
    uav_id      TEXT NOT NULL,
    public_key  TEXT NOT NULL,
    enrolled_at TEXT NOT NULL,
    PRIMARY KEY (network_id, uav_id)
)
"""


class UavKeys:
    """The enrolled UAVs of every network (see the module docstring)."""

    def __init__(self, path: Path | None, *, max_per_network: int = 64) -> None:
        """``path``: the SQLite file; None keeps the enrolment in memory only (tests)."""
        self.path = path
        self.max_per_network = max_per_network
        self._conn: sqlite3.Connection | None = None
        self._lock = threading.Lock()
        self._keys: dict[tuple[str, str], tuple[Ed25519PublicKey, EnrolledUav]] = {}

    def open(self) -> None:
        """Open the file, create the table and load every enrolled key."""
        if self.path is None or self._conn is not None:
            return
        try:
            conn = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
            conn.execute(_SCHEMA)
            rows = conn.execute(
                "SELECT network_id, uav_id, public_key, enrolled_at FROM uav_keys"
            ).fetchall()
        except sqlite3.Error as exc:
            raise StoreUnavailableError(f"cannot open the UAV keys in {self.path}: {exc}") from exc
        self._conn = conn
        for network_id, uav_id, public_key, enrolled_at in rows:
            try:
                self._remember(network_id, uav_id, public_key, datetime.fromisoformat(enrolled_at))
            except ValueError as exc:
                log.error("enrolled key of %s/%s unusable, ignored: %s", network_id, uav_id, exc)
        log.info("%d enrolled UAV keys loaded", len(self._keys))

    def close(self) -> None:
        with self._lock:
            conn, self._conn = self._conn, None
        if conn is not None:
            conn.close()

    def _remember(self, network_id: str, uav_id: str, public_key: str, at: datetime) -> EnrolledUav:
        public = parse_public_key(public_key)
        enrolled = EnrolledUav(
            network_id=network_id,
            uav_id=uav_id,
            public_key=public_key,
            fingerprint=fingerprint(public),
            enrolled_at=at,
        )
        self._keys[(network_id, uav_id)] = (public, enrolled)
        return enrolled

    def key(self, network_id: str, uav_id: str) -> Ed25519PublicKey | None:
        """The enrolled public key of a UAV, or None (not enrolled)."""
        found = self._keys.get((network_id, uav_id))
        return None if found is None else found[0]

    def count(self, network_id: str) -> int:
        """UAVs enrolled in a network."""
        return sum(1 for net, _ in list(self._keys) if net == network_id)

    def enrol(self, network_id: str, uav_id: str, public_key: str) -> tuple[EnrolledUav, bool]:
        """Enrol (or re-key) a UAV; the second value is True for a new enrolment.

        ``ValueError`` for a key that is not an Ed25519 public key, ``TooManyUavsError`` past
        ``max_per_network``."""
        parse_public_key(public_key)
        with self._lock:
            new = (network_id, uav_id) not in self._keys
            if new and self.count(network_id) >= self.max_per_network:
                raise TooManyUavsError(
                    f"network {network_id!r} has {self.max_per_network} enrolled UAVs, the most "
                    "allowed (EREP_MAX_UAVS_PER_NETWORK); revoke one first"
                )
            at = datetime.now(UTC)
            if self._conn is not None:
                try:
                    self._conn.execute(
                        "INSERT INTO uav_keys VALUES (?, ?, ?, ?) ON CONFLICT (network_id, uav_id)"
                        " DO UPDATE SET public_key = excluded.public_key,"
                        " enrolled_at = excluded.enrolled_at",
                        (network_id, uav_id, public_key, at.isoformat()),
                    )
                except sqlite3.Error as exc:
                    raise StoreUnavailableError(f"cannot enrol {uav_id!r}: {exc}") from exc
            enrolled = self._remember(network_id, uav_id, public_key, at)
        log.info("UAV %s of %r enrolled, key %s", uav_id, network_id, enrolled.fingerprint)
        return enrolled, new

    def revoke(self, network_id: str, uav_id: str) -> bool:
        """Revoke a UAV's key; False if it was not enrolled."""
        with self._lock:
            if (network_id, uav_id) not in self._keys:
                return False
            if self._conn is not None:
                try:
                    self._conn.execute(
                        "DELETE FROM uav_keys WHERE network_id = ? AND uav_id = ?",
                        (network_id, uav_id),
                    )
                except sqlite3.Error as exc:
                    raise StoreUnavailableError(f"cannot revoke {uav_id!r}: {exc}") from exc
            del self._keys[(network_id, uav_id)]
        log.info("UAV %s of %r revoked", uav_id, network_id)
        return True
