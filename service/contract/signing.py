"""Ed25519 signatures of Zenoh messages: plans from the station, telemetry and acks from UAVs.

A signed message keeps its payload as it is (a plain subscriber still reads the plan JSON); the
signature travels as the Zenoh *attachment*: the JSON of a ``SignatureHeader``. The signature
covers a domain tag, the header's fields (kind, key expression, network, UAV, plan version, issue
time, key id) and the payload's exact bytes, so nothing of it can be altered, moved to another
key or network, or given another version without the signature failing::

    b"erep-signature-v1\\n" + canonical JSON of the header without "signature" + b"\\n" + payload

As in MAVLink 2 signing, the receiver drops what is unsigned, signed by another key, altered, or
not newer than what it already took (``issued_ms`` and, for plans, ``version``): that check is the
receiver's, since only it knows what it took. Keys are raw 32-byte Ed25519 keys in base64 on the
wire; private keys are PKCS#8 PEM files of mode 0600. Needs the ``cryptography`` package (the
``agent`` and ``service`` extras), which is why ``service.contract`` does not re-export this.

>>> key = generate_private_key()
>>> attachment = sign(key, "plan", "erep/demo/plan", b'{"v":1}', network_id="demo", version=3)
>>> verify(key.public_key(), attachment, "plan", "erep/demo/plan", b'{"v":1}').version
3
>>> verify(key.public_key(), attachment, "plan", "erep/demo/plan", b'{"v":2}')
Traceback (most recent call last):
...
service.contract.signing.SignatureError: forged: the signature does not match the message
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import json
import os
import time
from pathlib import Path
from typing import Literal

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from service.contract.keys import KEY_ROOT

__all__ = [
    "CLOCK_SKEW_MS",
    "MAX_ATTACHMENT_BYTES",
    "KeyFileError",
    "SignatureError",
    "SignatureHeader",
    "SignedKind",
    "fingerprint",
    "generate_private_key",
    "load_or_create_private_key",
    "now_ms",
    "parse_public_key",
    "public_key_b64",
    "sign",
    "verify",
]

#: What a signature is about: a station's plan, a UAV's telemetry or its plan acknowledgement.
SignedKind = Literal["plan", "telemetry", "ack"]

#: An attachment longer than this is not a signature header (it is dropped before parsing).
MAX_ATTACHMENT_BYTES = 1024

#: How far in the future a signed message's issue time may be (the ends' clocks differ) [ms].
CLOCK_SKEW_MS = 5_000

_DOMAIN = b"erep-signature-v1\n"


class SignatureError(ValueError):
    """A message whose signature does not hold; ``reason`` is one word for counters and logs:
    ``unsigned``, ``malformed``, ``unknown-key`` or ``forged``."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason

    @property
    def counted_as(self) -> Literal["unsigned", "forged"]:
        """How both ends count the drop: ``unsigned``, or ``forged`` for any signature that does
        not hold (malformed, an unknown key, a wrong signature)."""
        return "unsigned" if self.reason == "unsigned" else "forged"


class KeyFileError(ValueError):
    """A key file that cannot be read, created or trusted (readable by others)."""


class SignatureHeader(BaseModel):
    """The attachment of a signed message (JSON)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    v: Literal[1] = 1
    kind: SignedKind
    key_expr: str = Field(max_length=256, description="The key expression it was put on")
    network_id: str = Field(max_length=64)
    uav_id: str | None = Field(None, max_length=64)
    version: int | None = Field(None, ge=1, le=2**63 - 1, description="Plan version (plans)")
    issued_ms: int = Field(ge=0, le=2**63 - 1, description="Issue time, Unix epoch [ms]")
    key_id: str = Field(max_length=64, description="fingerprint of the signing key")
    signature: str = Field("", max_length=128, description="Ed25519 signature, base64")

    def is_fresh(self, max_age_s: float, now: int | None = None) -> bool:
        """Issued at most ``max_age_s`` before ``now`` [Unix ms] (default: the current time) and
        at most ``CLOCK_SKEW_MS`` after it: anything older is a replay."""
        age_ms = (now_ms() if now is None else now) - self.issued_ms
        return -CLOCK_SKEW_MS <= age_ms <= max_age_s * 1000

    def signed_bytes(self, payload: bytes) -> bytes:
        """What the signature covers: domain tag, header without the signature, payload."""
        fields = self.model_dump(exclude={"signature"})
        canonical = json.dumps(fields, sort_keys=True, separators=(",", ":")).encode()
        return _DOMAIN + canonical + b"\n" + payload


def now_ms() -> int:
    """The current Unix time [ms]."""
    return time.time_ns() // 1_000_000


def generate_private_key() -> Ed25519PrivateKey:
    """A new Ed25519 private key."""
    return Ed25519PrivateKey.generate()


def _raw(public: Ed25519PublicKey) -> bytes:
    return public.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)


def public_key_b64(key: Ed25519PrivateKey | Ed25519PublicKey) -> str:
    """The raw 32-byte public key in standard base64 (what ``GET /station/key`` and the
    enrolment body carry)."""
    public = key.public_key() if isinstance(key, Ed25519PrivateKey) else key
    return base64.b64encode(_raw(public)).decode()


def fingerprint(key: Ed25519PrivateKey | Ed25519PublicKey) -> str:
    """``SHA256:`` and the first 16 bytes of the SHA-256 of the raw public key, in hex."""
    public = key.public_key() if isinstance(key, Ed25519PrivateKey) else key
    return "SHA256:" + hashlib.sha256(_raw(public)).hexdigest()[:32]


def parse_public_key(text: str) -> Ed25519PublicKey:
    """A public key from its base64 (raw 32 bytes) or a PEM ``PUBLIC KEY``; ``ValueError``
    naming what is wrong otherwise."""
    text = text.strip()
    if text.startswith("-----BEGIN"):
        try:
            loaded = serialization.load_pem_public_key(text.encode())
        except ValueError as exc:
            raise ValueError(f"not a PEM public key: {exc}") from None
        if not isinstance(loaded, Ed25519PublicKey):
            raise ValueError(f"a {type(loaded).__name__}, not an Ed25519 public key")
        return loaded
    try:
        raw = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError):
        raise ValueError("not base64: give the raw 32-byte Ed25519 public key in base64") from None
    if len(raw) != 32:
        raise ValueError(f"{len(raw)} bytes; an Ed25519 public key has 32")
    return Ed25519PublicKey.from_public_bytes(raw)


def load_or_create_private_key(path: Path) -> tuple[Ed25519PrivateKey, bool]:
    """The private key in ``path`` (PKCS#8 PEM), created with mode 0600 if missing; the second
    value says whether it was created. ``KeyFileError`` for a file others can read or that is not
    an Ed25519 key."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        return _load(path), False
    except OSError as exc:
        raise KeyFileError(f"cannot create the key file {path}: {exc}") from exc
    key = generate_private_key()
    pem = key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption(),
    )
    with os.fdopen(fd, "wb") as out:
        out.write(pem)
    return key, True


def _load(path: Path) -> Ed25519PrivateKey:
    try:
        mode = path.stat().st_mode & 0o777
        if mode & 0o077:
            raise KeyFileError(
                f"the key file {path} has mode {mode:04o}: others can read it; chmod 600 it"
            )
        loaded = serialization.load_pem_private_key(path.read_bytes(), password=None)
    except OSError as exc:
        raise KeyFileError(f"cannot read the key file {path}: {exc}") from exc
    except (ValueError, TypeError) as exc:
        raise KeyFileError(f"{path} is not an unencrypted PEM private key: {exc}") from None
    if not isinstance(loaded, Ed25519PrivateKey):
        raise KeyFileError(f"{path} holds a {type(loaded).__name__}, not an Ed25519 key")
    return loaded


def sign(
    key: Ed25519PrivateKey,
    kind: SignedKind,
    key_expr: str,
    payload: bytes,
    *,
    network_id: str,
    uav_id: str | None = None,
    version: int | None = None,
    issued_ms: int | None = None,
) -> bytes:
    """The attachment that signs ``payload`` put on ``key_expr`` (JSON of a ``SignatureHeader``)."""
    header = SignatureHeader(
        kind=kind,
        key_expr=key_expr,
        network_id=network_id,
        uav_id=uav_id,
        version=version,
        issued_ms=now_ms() if issued_ms is None else issued_ms,
        key_id=fingerprint(key),
    )
    signature = key.sign(header.signed_bytes(payload))
    signed = header.model_copy(update={"signature": base64.b64encode(signature).decode()})
    return signed.model_dump_json().encode()


def verify(
    public: Ed25519PublicKey,
    attachment: bytes | None,
    kind: SignedKind,
    key_expr: str,
    payload: bytes,
) -> SignatureHeader:
    """The header of a message signed by ``public`` for ``kind`` on ``key_expr``; raises
    ``SignatureError`` for anything else (no signature, another key, another key expression,
    another kind, an altered payload or header)."""
    if not attachment:
        raise SignatureError("unsigned", "no signature attachment")
    if len(attachment) > MAX_ATTACHMENT_BYTES:
        raise SignatureError("malformed", f"a {len(attachment)}-byte attachment")
    try:
        header = SignatureHeader.model_validate_json(attachment)
        signature = base64.b64decode(header.signature, validate=True)
    except (ValidationError, binascii.Error, ValueError):
        raise SignatureError("malformed", "the attachment is not a signature header") from None
    if header.key_id != fingerprint(public):
        raise SignatureError("unknown-key", f"signed by {header.key_id[:48]!r}")
    try:
        public.verify(signature, header.signed_bytes(payload))
    except InvalidSignature:
        raise SignatureError("forged", "the signature does not match the message") from None
    if header.kind != kind or header.key_expr != key_expr:
        raise SignatureError("forged", f"signed for {header.kind} on {header.key_expr!r}")
    parts = key_expr.split("/")
    if len(parts) < 3 or parts[0] != KEY_ROOT or parts[1] != header.network_id:
        raise SignatureError("forged", f"signed for network {header.network_id!r}")
    return header
