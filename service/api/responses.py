"""The error responses each route documents, as FastAPI ``responses`` entries; the JSON answer of
a stored item or its 404."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import anyio.to_thread
from fastapi import Response
from pydantic import BaseModel

from service.contract import Problem
from service.errors import NotFoundError

__all__ = ["problems", "stored_model_or_404", "stored_or_404"]

_K = TypeVar("_K")


_M = TypeVar("_M", bound=BaseModel)


async def stored_model_or_404(read: Callable[[_K], _M | None], key: _K, missing: str) -> _M:
    """``read(key)`` from the store (off the event loop), or 404 with ``missing``."""
    found = await anyio.to_thread.run_sync(read, key)
    if found is None:
        raise NotFoundError(missing)
    return found


async def stored_or_404(read: Callable[[_K], BaseModel | None], key: _K, missing: str) -> Response:
    """``read(key)`` from the store (off the event loop) as JSON, or 404 with ``missing``."""
    found = await stored_model_or_404(read, key, missing)
    return Response(found.model_dump_json(), media_type="application/json")


_DESCRIPTIONS: dict[int, str] = {
    401: "Missing or invalid bearer token (`unauthorized`); see `WWW-Authenticate`",
    404: "No such plan, network or enrolled UAV (`not-found`)",
    409: "The network has EREP_MAX_UAVS_PER_NETWORK enrolled UAVs (`too-many-uavs`)",
    408: "Body not in full within EREP_BODY_TIMEOUT_S of the headers (`body-timeout`); the "
    "connection is closed",
    413: "Body larger than EREP_MAX_BODY_BYTES (`payload-too-large`)",
    415: "Body not sent as application/json (`unsupported-media-type`)",
    422: "Invalid request (`invalid-request`, with field errors), demand above the fair share "
    "(`demand-exceeds-fair-share`) or no feasible relay position (`infeasible`)",
    503: "The plan store cannot write or read (`store-unavailable`), or EREP_MAX_QUEUED_PLANS "
    "requests already wait for a planner (`planner-busy`); nothing was stored",
}


_HEADERS: dict[int, dict[str, Any]] = {
    401: {
        "WWW-Authenticate": {
            "description": 'The challenge: `Bearer realm="erep"`',
            "required": True,
            "schema": {"type": "string"},
        }
    },
    503: {
        "Retry-After": {
            "description": "Seconds to wait before retrying",
            "schema": {"type": "integer"},
        }
    },
}


def problems(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` entries for these statuses, each an ``application/problem+json`` Problem."""
    entries: dict[int | str, dict[str, Any]] = {}
    for status in statuses:
        entry: dict[str, Any] = {"model": Problem, "description": _DESCRIPTIONS[status]}
        if status in _HEADERS:
            entry["headers"] = _HEADERS[status]
        entries[status] = entry
    return entries
