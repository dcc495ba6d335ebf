"""``GET /healthz`` (the process serves) and ``GET /readyz`` (the store and Zenoh work)."""

from __future__ import annotations

import anyio.to_thread
from fastapi import APIRouter, Request, Response, status

from erep_engine import __version__
from service.api.deps import Bus, StoreDep
from service.contract.messages import BusStatus, Health, Readiness

__all__ = ["router"]

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health, summary="Liveness")
async def healthz() -> Health:
    """Always 200 while the process serves requests."""
    return Health(version=__version__)


@router.get(
    "/readyz",
    response_model=Readiness,
    response_model_exclude_none=True,
    summary="Readiness: store reachable, Zenoh session open",
    responses={503: {"model": Readiness, "description": "The store or the Zenoh session fails"}},
)
async def readyz(request: Request, response: Response, store: StoreDep, bus: Bus) -> Readiness:
    """200 when the store answers (and its last write succeeded) and, if Zenoh is enabled, its
    session is open; 503 otherwise, with what fails."""
    store_status = await anyio.to_thread.run_sync(store.status)
    settings = request.app.state.settings
    if not settings.zenoh_enabled:
        bus_status = BusStatus(ok=True, enabled=False)
    elif bus is None:
        bus_status = BusStatus(ok=False)
    else:
        bus_status = bus.status()
    ready = store_status.ok and bus_status.ok
    if not ready:
        response.status_code = status.HTTP_503_SERVICE_UNAVAILABLE
    return Readiness(
        status="ready" if ready else "unavailable",
        store=store_status,
        bus=bus_status,
        planner=request.app.state.planner.status(),
    )
