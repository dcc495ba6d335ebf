"""Typed httpx clients of the central station: ``ErepClient`` (sync) and ``AsyncErepClient``.

Both return the service's pydantic models (``StoredPlan``, ``Plan``, ``PlanVersionPage``...) and
raise the engine's error classes from problem+json bodies, so remote and local planning fail the
same way::

    urn:erep:problem:invalid-request            -> InvalidRequestError
    urn:erep:problem:demand-exceeds-fair-share  -> DemandExceedsFairShareError
    urn:erep:problem:infeasible                 -> InfeasibleError
    any other 422 problem (non-finite-plan...)  -> InvalidRequestError
    503 planner-busy, after the retries         -> StationBusyError (a StationError)
    anything else (401, 404, 413, 415, 503...)  -> StationError (an ErepError) with .status
    no answer (refused, timeout)                -> StationUnreachableError (a StationError)

A ``POST /plan`` refused with 503 ``planner-busy`` was refused from its headers alone (the
station's queue was full; nothing was planned or stored), so it is safe to send again: both
clients do, ``busy_retries`` times (default 2), each after the ``Retry-After`` the station gave
(at most ``max_retry_wait_s``), stretched by up to a quarter at random so that refused clients do
not all come back at the same instant. Nothing else is retried.

``plan_remote(request, server, token)`` is the ``erep plan FILE --server URL`` entry point.
"""

from __future__ import annotations

import os
import random
import time
from collections.abc import Iterator
from contextlib import contextmanager
from email.utils import parsedate_to_datetime
from types import TracebackType
from typing import Any, Self, TypeVar
from uuid import UUID

import anyio
import httpx
from pydantic import BaseModel, ValidationError

from erep_engine.errors import (
    DemandExceedsFairShareError,
    ErepError,
    InfeasibleError,
    InvalidRequestError,
)
from erep_engine.schema import Plan, PlanRequest
from service.contract import (
    PROBLEM_TYPE_PREFIX,
    Health,
    NetworkPage,
    PlanVersionPage,
    Readiness,
    StoredPlan,
)

__all__ = [
    "AsyncErepClient",
    "ErepClient",
    "StationBusyError",
    "StationError",
    "StationUnreachableError",
    "plan_remote",
]


_ENGINE_ERRORS: dict[str, type[ErepError]] = {
    cls.code: cls for cls in (InvalidRequestError, DemandExceedsFairShareError, InfeasibleError)
}

M = TypeVar("M", bound=BaseModel)


class StationError(ErepError):
    """The station answered with an error that is not the engine's (or did not answer)."""

    code = "station-error"
    title = "Station error"

    def __init__(
        self,
        message: str,
        *,
        status: int | None = None,
        problem: dict[str, Any] | None = None,
        errors: list[dict[str, Any]] | None = None,
    ) -> None:
        super().__init__(message, errors=errors)
        #: HTTP status, or None when no answer came.
        self.status = status
        #: The problem+json body, when there was one.
        self.problem = problem or {}

    @property
    def problem_code(self) -> str | None:
        """The code of the problem type (``unauthorized``, ``not-found``...), if any."""
        kind = self.problem.get("type")
        if isinstance(kind, str) and kind.startswith(PROBLEM_TYPE_PREFIX):
            return kind.removeprefix(PROBLEM_TYPE_PREFIX)
        return None


class StationUnreachableError(StationError):
    """No HTTP answer: connection refused, timed out or broken."""

    code = "station-unreachable"
    title = "Station unreachable"


class StationBusyError(StationError):
    """503 ``planner-busy``: the station's planner queue was full, still after the retries."""

    code = "station-busy"
    title = "Station busy"

    def __init__(self, message: str, *, retry_after_s: float | None, **kwargs: Any) -> None:
        super().__init__(message, **kwargs)
        #: What the station's last ``Retry-After`` asked for [s] (None: no such header).
        self.retry_after_s = retry_after_s


#: The problem type of a request refused before it was read: safe to send again.
_BUSY = f"{PROBLEM_TYPE_PREFIX}planner-busy"


def _retry_after_s(response: httpx.Response) -> float | None:
    """``Retry-After`` in seconds: delay-seconds or an HTTP-date (RFC 9110, 10.2.3)."""
    value = response.headers.get("retry-after")
    if value is None:
        return None
    value = value.strip()
    if value.isdigit():
        return float(value)
    try:
        return max(0.0, parsedate_to_datetime(value).timestamp() - time.time())
    except (TypeError, ValueError):
        return None


def _is_busy(response: httpx.Response) -> bool:
    if response.status_code != 503:
        return False
    try:
        problem = response.json()
    except ValueError:
        return False
    return isinstance(problem, dict) and problem.get("type") == _BUSY


class _Retries:
    """The retries left to one request: ``wait_after(response)`` is how long to wait before
    sending it again, or None to keep this response (not a ``planner-busy`` refusal, or no retry
    left). The wait is the station's ``Retry-After`` (at most ``cap_s``) stretched by up to a
    quarter at random."""

    def __init__(self, retries: int, cap_s: float) -> None:
        self.left = retries
        self.cap_s = cap_s

    def wait_after(self, response: httpx.Response) -> float | None:
        if self.left <= 0 or not _is_busy(response):
            return None
        self.left -= 1
        return min(_retry_after_s(response) or 1.0, self.cap_s) * (1.0 + 0.25 * random.random())


@contextmanager
def _reaching(base_url: httpx.URL) -> Iterator[None]:
    """Raise ``StationUnreachableError`` for a request that got no HTTP answer."""
    try:
        yield
    except httpx.TransportError as exc:
        raise StationUnreachableError(f"no answer from {base_url}: {exc}") from exc


def _error_from(response: httpx.Response) -> ErepError:
    try:
        problem = response.json()
    except ValueError:
        problem = None
    if not isinstance(problem, dict):
        text = " ".join(response.text.split())[:200]
        return StationError(
            f"{response.request.method} {response.request.url.path}: HTTP {response.status_code}"
            + (f": {text}" if text else ""),
            status=response.status_code,
        )
    detail = str(problem.get("detail") or problem.get("title") or f"HTTP {response.status_code}")
    errors = problem.get("errors") if isinstance(problem.get("errors"), list) else None
    kind = str(problem.get("type", ""))
    engine_class = _ENGINE_ERRORS.get(kind.removeprefix(PROBLEM_TYPE_PREFIX))
    if engine_class is None and response.status_code == 422:
        engine_class = InvalidRequestError  # another refusal of the request (plan-timeout...)
    if engine_class is not None and kind.startswith(PROBLEM_TYPE_PREFIX):
        return engine_class(detail, errors=errors)
    if kind == _BUSY and response.status_code == 503:
        return StationBusyError(
            f"HTTP 503 {problem.get('title', '')}: {detail}".replace("  ", " "),
            retry_after_s=_retry_after_s(response),
            status=503,
            problem=problem,
            errors=errors,
        )
    return StationError(
        f"HTTP {response.status_code} {problem.get('title', '')}: {detail}".replace("  ", " "),
        status=response.status_code,
        problem=problem,
        errors=errors,
    )


def _parse(response: httpx.Response, model: type[M], *, expect: tuple[int, ...] = (200,)) -> M:
    if response.status_code not in expect:
        raise _error_from(response)
    try:
        return model.model_validate_json(response.content)
    except ValidationError as exc:
        raise StationError(
            f"the station's answer is not a valid {model.__name__}: {exc.error_count()} errors",
            status=response.status_code,
        ) from exc


def _headers(token: str | None) -> dict[str, str]:
    headers = {"Accept": "application/json"}
    if token:
        headers["Authorization"] = f"Bearer {token}"
    return headers


def _plan_body(request: PlanRequest) -> bytes:
    return request.model_dump_json(exclude_unset=True).encode()


_JSON = {"Content-Type": "application/json"}


class ErepClient:
    """Synchronous client of one station.

    ``ErepClient("http://127.0.0.1:8000", token=...)``; use it as a context manager, or call
    ``close()``. ``busy_retries`` and ``max_retry_wait_s``: how a ``planner-busy`` refusal is
    sent again (module docstring). ``transport`` lets tests pass an ``httpx`` transport.
    """

    def __init__(
        self,
        base_url: str,
        token: str | None = None,
        *,
        timeout: float = 30.0,
        busy_retries: int = 2,
        max_retry_wait_s: float = 10.0,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        self._http = httpx.Client(
            base_url=base_url, headers=_headers(token), timeout=timeout, transport=transport
        )
        self.busy_retries = busy_retries
        self.max_retry_wait_s = max_retry_wait_s

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self, _t: type[BaseException] | None, _e: BaseException | None, _tb: TracebackType | None
    ) -> None:
        self.close()

    def _send(self, method: str, url: str, **kwargs: Any) -> httpx.Response:
        retries = _Retries(self.busy_retries, self.max_retry_wait_s)
        with _reaching(self._http.base_url):
            response = self._http.request(method, url, **kwargs)
            while (wait := retries.wait_after(response)) is not None:
                time.sleep(wait)
                response = self._http.request(method, url, **kwargs)
        return response

    def plan(self, request: PlanRequest) -> StoredPlan:
        """``POST /plan``: plan, store as the network's next version and return it."""
        response = self._send("POST", "/plan", content=_plan_body(request), headers=_JSON)
        return _parse(response, StoredPlan, expect=(201,))

    def dry_run(self, request: PlanRequest) -> Plan:
        """``POST /plan?dry_run=true``: plan only, store nothing."""
        response = self._send(
            "POST", "/plan", params={"dry_run": "true"}, content=_plan_body(request), headers=_JSON
        )
        return _parse(response, Plan)

    def get_plan(self, plan_id: UUID | str) -> StoredPlan:
        """``GET /plans/{plan_id}``."""
        return _parse(self._send("GET", f"/plans/{plan_id}"), StoredPlan)

    def get_request(self, plan_id: UUID | str) -> PlanRequest:
        """``GET /plans/{plan_id}/request``: what the plan was planned from."""
        return _parse(self._send("GET", f"/plans/{plan_id}/request"), PlanRequest)

    def latest(self, network_id: str) -> StoredPlan:
        """``GET /networks/{network_id}/plan``: the network's newest version."""
        return _parse(self._send("GET", f"/networks/{network_id}/plan"), StoredPlan)

    def versions(self, network_id: str, *, limit: int = 20, offset: int = 0) -> PlanVersionPage:
        """``GET /networks/{network_id}/plans``: a page of versions, newest first."""
        response = self._send(
            "GET", f"/networks/{network_id}/plans", params={"limit": limit, "offset": offset}
        )
        return _parse(response, PlanVersionPage)

    def networks(self, *, limit: int = 50, offset: int = 0) -> NetworkPage:
        """``GET /networks``."""
        response = self._send("GET", "/networks", params={"limit": limit, "offset": offset})
        return _parse(response, NetworkPage)

    def health(self) -> Health:
        """``GET /healthz``."""
        return _parse(self._send("GET", "/healthz"), Health)

    def readiness(self) -> Readiness:
        """``GET /readyz`` (a 503 answer is returned too: it says what is not ready)."""
        return _parse(self._send("GET", "/readyz"), Readiness, expect=(200, 503))


class AsyncErepClient:
    """The asyncio twin of ``ErepClient``: same methods, awaited."""

    def __init__(
        self,
        base_url: str,
        token: str | None = None,
        *,
        timeout: float = 30.0,
        busy_retries: int = 2,
        max_retry_wait_s: float = 10.0,
        transport: httpx.AsyncBaseTransport | None = None,
    ) -> None:
        self._http = httpx.AsyncClient(
            base_url=base_url, headers=_headers(token), timeout=timeout, transport=transport
        )
        self.busy_retries = busy_retries
        self.max_retry_wait_s = max_retry_wait_s

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> Self:
        return self

    async def __aexit__(
        self, _t: type[BaseException] | None, _e: BaseException | None, _tb: TracebackType | None
    ) -> None:
        await self.aclose()

    async def _send(self, method: str, url: str, **kwargs: Any) -> httpx.Response:
        retries = _Retries(self.busy_retries, self.max_retry_wait_s)
        with _reaching(self._http.base_url):
            response = await self._http.request(method, url, **kwargs)
            while (wait := retries.wait_after(response)) is not None:
                await anyio.sleep(wait)
                response = await self._http.request(method, url, **kwargs)
        return response

    async def plan(self, request: PlanRequest) -> StoredPlan:
        response = await self._send("POST", "/plan", content=_plan_body(request), headers=_JSON)
        return _parse(response, StoredPlan, expect=(201,))

    async def dry_run(self, request: PlanRequest) -> Plan:
        response = await self._send(
            "POST", "/plan", params={"dry_run": "true"}, content=_plan_body(request), headers=_JSON
        )
        return _parse(response, Plan)

    async def get_plan(self, plan_id: UUID | str) -> StoredPlan:
        return _parse(await self._send("GET", f"/plans/{plan_id}"), StoredPlan)

    async def get_request(self, plan_id: UUID | str) -> PlanRequest:
        return _parse(await self._send("GET", f"/plans/{plan_id}/request"), PlanRequest)

    async def latest(self, network_id: str) -> StoredPlan:
        return _parse(await self._send("GET", f"/networks/{network_id}/plan"), StoredPlan)

    async def versions(
        self, network_id: str, *, limit: int = 20, offset: int = 0
    ) -> PlanVersionPage:
        response = await self._send(
            "GET", f"/networks/{network_id}/plans", params={"limit": limit, "offset": offset}
        )
        return _parse(response, PlanVersionPage)

    async def networks(self, *, limit: int = 50, offset: int = 0) -> NetworkPage:
        response = await self._send("GET", "/networks", params={"limit": limit, "offset": offset})
        return _parse(response, NetworkPage)

    async def health(self) -> Health:
        return _parse(await self._send("GET", "/healthz"), Health)

    async def readiness(self) -> Readiness:
        return _parse(await self._send("GET", "/readyz"), Readiness, expect=(200, 503))


def plan_remote(request: PlanRequest, server: str, token: str | None = None) -> Plan:
    """Plan on a station (``erep plan FILE --server URL [--token T]``); the token defaults to
    ``EREP_API_TOKEN``. Returns the stored plan, with its ``plan_id`` and ``version``."""
    token = token if token is not None else os.environ.get("EREP_API_TOKEN") or None
    with ErepClient(server, token) as client:
        return client.plan(request)
