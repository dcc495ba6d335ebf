"""Every exception as an RFC 9457 ``application/problem+json`` response: the one mapping.

=================================  ======  ===========================================
exception                          status  problem type (``urn:erep:problem:<code>``)
=================================  ======  ===========================================
``RequestValidationError``         422     ``invalid-request`` (with the field errors)
``ErepError`` (the engine's)       422     its ``code``: ``invalid-request``,
                                           ``demand-exceeds-fair-share``, ``infeasible``
``ServiceError`` (the station's)   its     its ``code`` (the tree in ``service.errors``)
``HTTPException`` (routing)        its     ``not-found``, ``method-not-allowed``, ...
anything else (a bug)              500     ``internal-error``, logged, no traceback sent
=================================  ======  ===========================================
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import Response

from erep_engine.errors import ErepError, describe_errors, field_errors
from service.auth import check_write_token
from service.contract import problem_type
from service.errors import ServiceError, UnauthorizedError

__all__ = [
    "PROBLEM_MEDIA_TYPE",
    "install_error_handlers",
    "problem_response",
    "service_error_response",
]

log = logging.getLogger(__name__)

PROBLEM_MEDIA_TYPE = "application/problem+json"

_HTTP_CODES: dict[int, tuple[str, str]] = {
    400: ("bad-request", "Bad request"),
    401: ("unauthorized", "Missing or invalid bearer token"),
    404: ("not-found", "Not found"),
    405: ("method-not-allowed", "Method not allowed"),
    413: ("payload-too-large", "Request body too large"),
    415: ("unsupported-media-type", "Unsupported media type"),
    422: ("invalid-request", "Invalid planning request"),
    500: ("internal-error", "Internal error"),
    503: ("unavailable", "Service unavailable"),
}


def problem_response(
    status: int,
    code: str,
    title: str,
    detail: str,
    *,
    instance: str | None = None,
    errors: list[dict[str, Any]] | None = None,
    headers: Mapping[str, str] | None = None,
) -> Response:
    """An ``application/problem+json`` response."""
    body: dict[str, Any] = {
        "type": problem_type(code),
        "title": title,
        "status": status,
        "detail": detail,
        "instance": instance,
    }
    if errors is not None:
        body["errors"] = errors
    return Response(
        content=json.dumps(body, allow_nan=False, ensure_ascii=False),
        status_code=status,
        media_type=PROBLEM_MEDIA_TYPE,
        headers=dict(headers or {}),
    )


def _instance(request: Request) -> str:
    return request.url.path


async def _unauthorized(request: Request) -> Response | None:
    """The 401 for a write without the token, checked where the route's dependencies have not
    run yet: FastAPI parses the JSON body first, and a client without the token must learn
    nothing about its body (401 before 422, as for a well-formed body)."""
    try:
        await check_write_token(request)
    except UnauthorizedError as denied:
        return await _on_service_error(request, denied)
    return None


def _line_and_column(body: bytes, offset: int) -> tuple[int, int]:
    """1-based line and column of a character offset of the body (as JSON decoders count).

    >>> _line_and_column(b'{\n  "a": }', 10)
    (2, 8)
    """
    before = body.decode("utf-8", errors="replace")[:offset]
    return before.count("\n") + 1, offset - (before.rfind("\n") + 1) + 1


async def _on_validation_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, RequestValidationError)
    errors = field_errors(exc.errors())
    malformed = [e for e in errors if e["type"] == "json_invalid"]
    if (
        request.method == "POST"
        and malformed
        and (denied := await _unauthorized(request)) is not None
    ):
        return denied
    for error in malformed:  # ["body", 19] -> ["body"], "... at line 1 column 20"
        if len(error["loc"]) == 2 and isinstance(error["loc"][1], int):
            line, column = _line_and_column(await request.body(), error["loc"][1])
            error["loc"] = ["body"]
            error["msg"] = f"{error['msg']} at line {line} column {column}"
    in_body = all(e["loc"][:1] == ["body"] for e in errors)
    return problem_response(
        422,
        "invalid-request",
        "Invalid planning request" if in_body else "Invalid request",
        describe_errors(errors, limit=1),
        instance=_instance(request),
        errors=errors,
    )


async def _on_engine_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, ErepError)
    errors = field_errors(exc.errors) if exc.errors else None
    for error in errors or ():  # the engine's locations are in the body, as the validator's are
        if error["loc"][:1] not in (["body"], ["plan"]):  # (or in the plan it would have made)
            error["loc"] = ["body", *error["loc"]]
    return problem_response(
        422, exc.code, exc.title, str(exc), instance=_instance(request), errors=errors
    )


def service_error_response(exc: ServiceError, instance: str | None) -> Response:
    """The problem of a ``ServiceError``: its status, code, title, detail (and hint), field
    errors and headers. The handler below and the ASGI middlewares that refuse before any route
    (``service.admission``, ``service.limits``) all answer with it."""
    detail = f"{exc.detail}; {exc.hint}" if exc.hint else exc.detail
    return problem_response(
        exc.status,
        exc.code,
        exc.title,
        detail,
        instance=instance,
        errors=exc.errors,
        headers=exc.headers,
    )


async def _on_service_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, ServiceError)
    if exc.status >= 500:
        log.error("%s on %s %s: %s", exc.code, request.method, request.url.path, exc.detail)
    return service_error_response(exc, _instance(request))


#: FastAPI's detail when the body cannot be decoded at all (not UTF-8, integers of more than
#: 4300 digits, nesting deeper than the recursion limit): the same problem as malformed JSON.
_UNPARSABLE_BODY = "There was an error parsing the body"


async def _on_http_exception(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, StarletteHTTPException)
    if exc.status_code == 400 and exc.detail == _UNPARSABLE_BODY:
        if (denied := await _unauthorized(request)) is not None:
            return denied
        cause = exc.__cause__
        reason = f"{type(cause).__name__}: {cause}"[:200] if cause is not None else "undecodable"
        errors = [{"loc": ["body"], "msg": f"JSON decode error: {reason}", "type": "json_invalid"}]
        return problem_response(
            422,
            "invalid-request",
            "Invalid planning request",
            describe_errors(errors, limit=1),
            instance=_instance(request),
            errors=errors,
        )
    code, title = _HTTP_CODES.get(exc.status_code, (f"http-{exc.status_code}", "HTTP error"))
    detail = exc.detail if isinstance(exc.detail, str) else title
    if exc.status_code == 404 and detail == "Not Found":
        detail = f"no route {request.url.path}"
    return problem_response(
        exc.status_code,
        code,
        title,
        detail,
        instance=_instance(request),
        headers=exc.headers,
    )


async def _on_unexpected(request: Request, exc: Exception) -> Response:
    log.exception("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return problem_response(
        500,
        "internal-error",
        "Internal error",
        "the station failed to handle the request; the error is logged",
        instance=_instance(request),
    )


def install_error_handlers(app: FastAPI) -> None:
    """Register the handlers that turn every exception into a problem+json response."""
    app.add_exception_handler(RequestValidationError, _on_validation_error)
    app.add_exception_handler(ErepError, _on_engine_error)
    app.add_exception_handler(ServiceError, _on_service_error)
    app.add_exception_handler(StarletteHTTPException, _on_http_exception)
    app.add_exception_handler(Exception, _on_unexpected)
