"""ASGI middleware admitting ``POST /plan`` to the planner's queue before its body is read.

A request beyond ``EREP_MAX_QUEUED_PLANS`` waiting ones is refused with 503 ``planner-busy`` and
``Retry-After`` from its headers alone: its body is neither read, parsed nor validated, so that a
refusal costs the station almost nothing and the requests it admits keep their latency. An
admitted request holds its place from its headers until its answer (reading, validation,
planning and storing), so that requests being parsed are counted too. Only requests that carry
the write token (or any, when the station has none) take a place: one without it goes on to its
401 and cannot hold the queue by sending its body slowly.
"""

from __future__ import annotations

from starlette.requests import Request
from starlette.types import ASGIApp, Receive, Scope, Send

from service.api.problems import service_error_response
from service.auth import check_write_token
from service.errors import PlannerBusyError, UnauthorizedError
from service.planning import Admission, Planner

__all__ = ["ADMISSION_SCOPE_KEY", "AdmissionMiddleware", "admission_of"]

#: The scope key under which an admitted request carries its ``Admission`` to the route.
ADMISSION_SCOPE_KEY = "erep.admission"


def admission_of(scope: Scope) -> Admission | None:
    """The admission the middleware gave this request, if any."""
    admission = scope.get(ADMISSION_SCOPE_KEY)
    return admission if isinstance(admission, Admission) else None


class AdmissionMiddleware:
    """Refuse ``POST`` on ``paths`` with an immediate 503 while the planner's queue is full."""

    def __init__(self, app: ASGIApp, paths: frozenset[str] = frozenset({"/plan"})) -> None:
        self.app = app
        self.paths = paths

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] != "POST" or _path(scope) not in self.paths:
            await self.app(scope, receive, send)
            return
        state = scope["app"].state
        planner: Planner | None = getattr(state, "planner", None)
        if planner is None or not await _authorised(scope):
            await self.app(scope, receive, send)  # the route answers (401, 503 not started)
            return
        try:
            admission = planner.admit()
        except PlannerBusyError as busy:
            await service_error_response(busy, scope.get("path"))(scope, receive, send)
            return
        scope[ADMISSION_SCOPE_KEY] = admission
        try:
            await self.app(scope, receive, send)
        finally:
            admission.release()


def _path(scope: Scope) -> str:
    path: str = scope["path"]
    root: str = scope.get("root_path", "")
    return path[len(root) :] if root and path.startswith(root) else path


async def _authorised(scope: Scope) -> bool:
    """Whether the request passes the routes' own write check (``service.auth``)."""
    try:
        await check_write_token(Request(scope))
    except UnauthorizedError:
        return False
    return True
