"""The service's settings: one pydantic-settings object, read from ``EREP_*`` environment variables.

Every setting has a default that is safe on one machine (loopback, no token, ``./erep-data``);
``docs/service.md`` lists them. Placeholder secrets ("changeme", ...) are refused at start-up.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from erep_engine.schema import ID_PATTERN
from service.contract.acl import STATION_COMMON_NAME
from service.contract.keys import DEFAULT_ZENOH_ENDPOINT

__all__ = ["MIN_TOKEN_LENGTH", "PLACEHOLDER_TOKENS", "Settings", "is_loopback"]

#: Tokens that are somebody's example, never a secret: refused whatever their case.
PLACEHOLDER_TOKENS = frozenset(
    {
        "changeme",
        "change-me",
        "change_me",
        "changethis",
        "secret",
        "token",
        "password",
        "example",
        "test",
        "xxx",
        "todo",
        "none",
        "null",
    }
)

#: A bearer token shorter than this is guessable; ``secrets.token_urlsafe(32)`` gives 43 chars.
MIN_TOKEN_LENGTH = 16

_LOOPBACK_NAMES = frozenset({"localhost", "ip6-localhost", "ip6-loopback"})


def is_loopback(host: str) -> bool:
    """True for ``localhost``, ``127.0.0.0/8`` and ``::1``: addresses no other machine reaches.

    >>> is_loopback("127.0.0.1"), is_loopback("::1"), is_loopback("0.0.0.0"), is_loopback("")
    (True, True, False, False)
    """
    import ipaddress

    name = host.strip().strip("[]").lower()
    if name in _LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def _default_plan_workers() -> int:
    import os

    return min(4, os.cpu_count() or 1)


def _split_list(value: object) -> object:
    """``a,b`` or a JSON list in the environment; a list when given in Python."""
    if isinstance(value, str):
        text = value.strip()
        if text.startswith("["):
            import json

            return json.loads(text)
        return [item.strip() for item in text.split(",") if item.strip()]
    return value


class Settings(BaseSettings):
    """Settings of the central station. Environment: ``EREP_<NAME>`` (e.g. ``EREP_API_TOKEN``)."""

    model_config = SettingsConfigDict(
        env_prefix="EREP_", extra="ignore", frozen=True, validate_default=True
    )

    # -- network and auth -------------------------------------------------------------------
    host: str = Field("127.0.0.1", description="Address `erep serve` binds")
    port: Annotated[int, Field(ge=0, le=65535)] = Field(8000, description="Port `erep serve` binds")
    api_token: SecretStr | None = Field(
        None,
        description="Bearer token required on writes (and reads if read_requires_token); "
        "required when host is not loopback",
    )
    read_requires_token: bool = Field(
        False, description="Require the token on `GET` too (not on `/healthz`, `/readyz`)"
    )

    # -- store ------------------------------------------------------------------------------
    data_dir: Path = Field(
        Path("erep-data"), description="Directory of the store; the file is `<dir>/erep.sqlite3`"
    )
    store_busy_timeout_ms: Annotated[int, Field(ge=0, le=600_000)] = Field(
        5000, description="How long a write waits for a lock held elsewhere before 503 [ms]"
    )

    # -- limits -----------------------------------------------------------------------------
    max_body_bytes: Annotated[int, Field(ge=1024, le=1 << 30)] = Field(
        1 << 20, description="Largest request body accepted; larger gets 413 [bytes]"
    )
    body_timeout_s: Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False)] = Field(
        10.0,
        description="A request body not in full within this after its headers gets 408 "
        "`body-timeout` (a stalled upload cannot hold a planner's place) [s]",
    )
    max_faps: Annotated[int, Field(ge=1, le=10_000)] = Field(
        256, description="Most FAPs in one plan request; more gets 422"
    )
    max_concurrent_plans: Annotated[int, Field(ge=1, le=256)] = Field(
        8, description="Plans in progress at once; further requests wait their turn"
    )
    max_queued_plans: Annotated[int, Field(ge=0, le=100_000)] = Field(
        8,
        description="Requests waiting for a planner at most; beyond, an immediate 503 "
        "planner-busy with Retry-After",
    )
    plan_timeout_s: Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False)] = Field(
        30.0,
        description="A plan still running after this is stopped (its worker process killed "
        "and replaced); the request gets 503 `plan-timeout` [s]",
    )
    plan_workers: Annotated[int, Field(ge=0, le=64)] = Field(
        default_factory=_default_plan_workers,
        description="Planning worker processes; `0` plans in threads of the server",
        json_schema_extra={"doc_default": "CPUs, at most 4"},
    )

    # -- server -----------------------------------------------------------------------------
    log_level: Literal["critical", "error", "warning", "info", "debug"] = Field(
        "info", description="`critical`, `error`, `warning`, `info` or `debug`"
    )
    access_log: bool = Field(True, description="Log every request (uvicorn access log)")

    # -- zenoh (service/pubsub.py) ----------------------------------------------------------
    zenoh_enabled: bool = Field(True, description="Open the Zenoh session and push plans")
    zenoh_mode: Literal["router", "peer", "client"] = Field(
        "router", description="Zenoh mode of the station's session"
    )
    zenoh_listen: Annotated[list[str], NoDecode] = Field(
        default_factory=lambda: [DEFAULT_ZENOH_ENDPOINT],
        description="Zenoh listen endpoints (comma-separated or a JSON list)",
    )
    zenoh_connect: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="Zenoh endpoints to connect to (comma-separated)"
    )
    zenoh_config_file: Path | None = Field(
        None,
        description="A Zenoh JSON5 config file, taken whole (the mode and endpoints above are "
        "then ignored)",
    )
    zenoh_tls_cert: Path | None = Field(
        None, description="PEM certificate of the station's Zenoh TLS listener (tls/ endpoints)"
    )
    zenoh_tls_key: Path | None = Field(None, description="PEM private key of that certificate")
    zenoh_tls_ca: Path | None = Field(
        None,
        description="PEM CA: clients must present a certificate it signed (mutual TLS), and "
        "access control by certificate common name applies",
    )
    zenoh_acl_uavs: Annotated[list[str] | None, NoDecode] = Field(
        None,
        description="UAV ids (their certificates' common names): the embedded router applies "
        "Zenoh access control, only the station puts plans and each UAV only under its own "
        "erep/*/uav/<id> (comma-separated; needs EREP_ZENOH_TLS_CA)",
    )
    zenoh_allow_plaintext: bool = Field(
        False, description="Allow a tcp/ Zenoh listener beyond loopback (no TLS)"
    )

    # -- trust (service/contract/signing.py, service/fleet.py) -----------------------------
    signing_key_file: Path | None = Field(
        None,
        description="Ed25519 key signing every plan sent on Zenoh (PEM, mode 0600); default "
        "<data_dir>/station-signing-key.pem, created on first start",
    )
    max_uavs_per_network: Annotated[int, Field(ge=1, le=10_000)] = Field(
        64, description="UAVs enrolled and tracked per network at most"
    )
    uav_stale_s: Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False)] = Field(
        10.0, description="A UAV is listed while its signed telemetry is at most this old [s]"
    )

    @field_validator("zenoh_listen", "zenoh_connect", mode="before")
    @classmethod
    def _endpoint_list(cls, value: object) -> object:
        return _split_list(value)

    @field_validator("zenoh_acl_uavs", mode="before")
    @classmethod
    def _uav_list(cls, value: object) -> object:
        return None if value is None else _split_list(value)

    @field_validator("zenoh_acl_uavs")
    @classmethod
    def _uav_ids(cls, value: list[str] | None) -> list[str] | None:
        import re

        for uav in value or ():
            if not re.fullmatch(ID_PATTERN, uav) or uav == STATION_COMMON_NAME:
                raise ValueError(f"EREP_ZENOH_ACL_UAVS: {uav!r} is not a UAV id")
        return value

    @field_validator("api_token")
    @classmethod
    def _real_secret(cls, value: SecretStr | None) -> SecretStr | None:
        if value is None:
            return None
        token = value.get_secret_value()
        if token.strip() == "":
            return None
        if token.strip().lower() in PLACEHOLDER_TOKENS or token.strip("<>{}$ ").lower() in (
            PLACEHOLDER_TOKENS
        ):
            raise ValueError(
                "EREP_API_TOKEN is a placeholder; set a real secret, e.g. "
                "python -c 'import secrets; print(secrets.token_urlsafe(32))'"
            )
        if len(token) < MIN_TOKEN_LENGTH:
            raise ValueError(
                f"EREP_API_TOKEN has {len(token)} characters; at least {MIN_TOKEN_LENGTH} "
                "are required"
            )
        if token != token.strip() or any(c.isspace() for c in token):
            raise ValueError("EREP_API_TOKEN must not contain whitespace")
        return value

    @model_validator(mode="after")
    def _reads_need_a_token(self) -> Settings:
        if self.read_requires_token and self.api_token is None:
            raise ValueError("EREP_READ_REQUIRES_TOKEN=true needs EREP_API_TOKEN")
        return self

    @model_validator(mode="after")
    def _tls_pair(self) -> Settings:
        if (self.zenoh_tls_cert is None) != (self.zenoh_tls_key is None):
            raise ValueError("EREP_ZENOH_TLS_CERT and EREP_ZENOH_TLS_KEY go together")
        if self.zenoh_tls_ca is not None and self.zenoh_tls_cert is None:
            raise ValueError("EREP_ZENOH_TLS_CA needs EREP_ZENOH_TLS_CERT and EREP_ZENOH_TLS_KEY")
        if self.zenoh_acl_uavs is not None and self.zenoh_tls_ca is None:
            raise ValueError(
                "EREP_ZENOH_ACL_UAVS needs EREP_ZENOH_TLS_CA: access control names clients by "
                "their certificates (mutual TLS)"
            )
        return self

    @property
    def key_path(self) -> Path:
        """The signing key file (default ``<data_dir>/station-signing-key.pem``)."""
        return self.signing_key_file or self.data_dir / "station-signing-key.pem"

    @property
    def db_path(self) -> Path:
        """The SQLite file: ``<data_dir>/erep.sqlite3``."""
        return self.data_dir / "erep.sqlite3"

    def token(self) -> str | None:
        """The bearer token in clear, or None when writes are open."""
        return None if self.api_token is None else self.api_token.get_secret_value()
