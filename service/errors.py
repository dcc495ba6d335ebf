"""Every error the station answers: one tree, each class with its HTTP status and problem code.

::

    ServiceError                       status  problem type (``urn:erep:problem:<code>``)
    ├── UnauthorizedError              401     ``unauthorized`` (with ``WWW-Authenticate``)
    ├── NotFoundError                  404     ``not-found``
    ├── BodyTimeoutError               408     ``body-timeout`` (EREP_BODY_TIMEOUT_S)
    ├── TooManyUavsError               409     ``too-many-uavs`` (EREP_MAX_UAVS_PER_NETWORK)
    ├── PayloadTooLargeError           413     ``payload-too-large``
    ├── UnsupportedMediaTypeError      415     ``unsupported-media-type``
    ├── StoreUnavailableError          503     ``store-unavailable`` (nothing was stored)
    ├── PlannerUnavailableError        503     ``planner-unavailable`` (a worker died)
    │   ├── PlanTimeoutError           503     ``plan-timeout`` (the station's time budget)
    │   └── PlannerBusyError           503     ``planner-busy`` (EREP_MAX_QUEUED_PLANS waiting)
    ├── PubSubUnavailableError         503     ``pubsub-unavailable`` (no Zenoh session)
    ├── BusConfigError                 503     ``pubsub-unavailable`` (unusable Zenoh settings)
    ├── PlannerInternalError           500     ``internal-error`` (a bug of the engine)
    └── StationStartError              (none)  the station refuses to start
        └── InsecureTransportError     (none)  plaintext Zenoh beyond loopback

The engine's own errors (``erep_engine.errors``: invalid request, demand above the fair share,
infeasible) are the client's: 422 with their own codes. ``service.api.problems`` turns each of
these into an RFC 9457 ``application/problem+json`` response; it is the only place that does.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = [
    "BusConfigError",
    "InsecureTransportError",
    "NotFoundError",
    "PayloadTooLargeError",
    "PlanTimeoutError",
    "PlannerBusyError",
    "PlannerInternalError",
    "PlannerUnavailableError",
    "PubSubUnavailableError",
    "ServiceError",
    "StationStartError",
    "StoreUnavailableError",
    "TooManyUavsError",
    "UnauthorizedError",
    "UnsupportedMediaTypeError",
]


class ServiceError(Exception):
    """An error of the service itself (not of the engine), with its status and problem code."""

    status: int = 500
    code: str = "internal-error"
    title: str = "Internal error"
    #: Appended to the detail of the problem: what the client should know or do.
    hint: str = ""

    def __init__(
        self,
        detail: str,
        *,
        headers: Mapping[str, str] | None = None,
        errors: list[dict[str, Any]] | None = None,
    ) -> None:
        super().__init__(detail)
        self.detail = detail
        self.headers = dict(headers or {})
        #: Field errors (``loc``, ``msg``, ``type``) for the problem's ``errors``, if any.
        self.errors = errors


class UnauthorizedError(ServiceError):
    """No bearer token, or not the right one."""

    status = 401
    code = "unauthorized"
    title = "Missing or invalid bearer token"


class NotFoundError(ServiceError):
    """No such plan or network."""

    status = 404
    code = "not-found"
    title = "Not found"


class BodyTimeoutError(ServiceError):
    """The body did not arrive in full within ``EREP_BODY_TIMEOUT_S``."""

    status = 408
    code = "body-timeout"
    title = "Request body too slow"

    def __init__(self, message: str) -> None:
        super().__init__(message, headers={"Connection": "close"})


class PayloadTooLargeError(ServiceError):
    """The body is larger than ``EREP_MAX_BODY_BYTES``."""

    status = 413
    code = "payload-too-large"
    title = "Request body too large"


class UnsupportedMediaTypeError(ServiceError):
    """The body is not ``application/json``."""

    status = 415
    code = "unsupported-media-type"
    title = "Unsupported media type"


class TooManyUavsError(ServiceError):
    """Enrolling one more UAV would pass ``EREP_MAX_UAVS_PER_NETWORK``."""

    status = 409
    code = "too-many-uavs"
    title = "Too many UAVs in the network"


class _UnavailableError(ServiceError):
    """A 503: the station cannot serve this now; ``Retry-After`` says when to try again."""

    status = 503

    def __init__(self, detail: str, *, headers: Mapping[str, str] | None = None) -> None:
        super().__init__(detail, headers={"Retry-After": "1", **(headers or {})})


class StoreUnavailableError(_UnavailableError):
    """The SQLite store cannot be read or written (locked past the busy timeout, disk full)."""

    code = "store-unavailable"
    title = "Plan store unavailable"
    hint = "nothing was stored, retry later"


class PlannerUnavailableError(_UnavailableError):
    """A planning worker process died (killed, out of memory); the next request gets a new one."""

    code = "planner-unavailable"
    title = "Planner unavailable"
    hint = "nothing was stored"


class PlanTimeoutError(PlannerUnavailableError):
    """Planning took longer than ``EREP_PLAN_TIMEOUT_S``: the station's budget, not a bad body."""

    code = "plan-timeout"
    title = "Planning took too long"
    hint = "nothing was stored; plan fewer FAPs, or a coarser grid_step_m with geometry 'grid'"


class PlannerBusyError(PlannerUnavailableError):
    """``EREP_MAX_QUEUED_PLANS`` requests already wait for a planner: refused at once, so that
    the answered requests keep their latency (backpressure instead of an unbounded queue)."""

    code = "planner-busy"
    title = "Planner busy"
    hint = "nothing was stored; retry after the Retry-After delay"


class PubSubUnavailableError(_UnavailableError):
    """The station has no Zenoh session (disabled, or it failed to open)."""

    code = "pubsub-unavailable"
    title = "No Zenoh session"


class BusConfigError(PubSubUnavailableError):
    """The station's Zenoh settings cannot be used (an unreadable or invalid config file)."""


class StationStartError(ServiceError):
    """The station cannot start (its Zenoh endpoint is taken, its store cannot open): the
    command says so in one line and exits 1."""


class PlannerInternalError(ServiceError):
    """The engine failed in a way it does not mean to (a bug): a 500, logged."""


class InsecureTransportError(StationStartError):
    """The station would listen for Zenoh beyond loopback without TLS (refused unless
    ``EREP_ZENOH_ALLOW_PLAINTEXT=true``)."""
