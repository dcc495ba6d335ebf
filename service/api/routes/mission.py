"""``GET /plans/{plan_id}/mission``: a stored plan as a file an autopilot or a GIS loads."""

from __future__ import annotations

from typing import Annotated
from uuid import UUID

from fastapi import APIRouter, Path, Query, Response

from erep_engine.mission import MissionFormat, mission_text
from service.api.deps import ReadAccess, StoreDep
from service.api.responses import problems, stored_model_or_404
from service.contract import Problem

__all__ = ["MISSION_FORMATS", "router"]

router = APIRouter(tags=["plans"])


#: Media type and file name suffix of each format.
MISSION_FORMATS: dict[str, tuple[str, str]] = {
    "qgc": ("application/json", "plan"),
    "wpl": ("text/plain; charset=utf-8", "waypoints"),
    "geojson": ("application/geo+json", "geojson"),
}


@router.get(
    "/plans/{plan_id}/mission",
    summary="A stored plan as a QGroundControl plan, a QGC WPL 110 mission or GeoJSON",
    response_class=Response,
    responses={
        200: {
            "description": "The mission file (Content-Disposition names it)",
            "content": {
                "application/json": {"schema": {"type": "object"}},
                "text/plain": {"schema": {"type": "string"}},
                "application/geo+json": {"schema": {"type": "object"}},
            },
        },
        **problems(401, 404, 503),
        422: {
            "model": Problem,
            "description": "The plan has no `options.origin` (`no-origin`), or a query "
            "parameter is out of range (`invalid-request`)",
        },
    },
)
async def get_mission(
    plan_id: Annotated[UUID, Path(description="The plan_id of a stored plan")],
    store: StoreDep,
    _auth: ReadAccess,
    format: Annotated[
        MissionFormat,
        Query(description="qgc: QGroundControl .plan; wpl: QGC WPL 110 text; geojson"),
    ] = "qgc",
    loops: Annotated[
        int | None,
        Query(
            ge=1,
            le=1_000_000,
            description="Times the loop is flown; default: what the "
            "predicted endurance allows, less a 20 % reserve",
        ),
    ] = None,
) -> Response:
    """The mission of a plan planned with `options.origin`: take off to the loop's altitude, fly
    the loop at the plan's speeds, repeat it (a jump item), return to launch; altitudes relative
    to home (the origin). A plan without an origin is a 422 `no-origin`."""
    stored = await stored_model_or_404(store.get, plan_id, f"no plan {plan_id}")
    media_type, suffix = MISSION_FORMATS[format]
    body = mission_text(stored, format, loops)
    name = f"{stored.network_id}-v{stored.version}.{suffix}"
    return Response(
        body,
        media_type=media_type,
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )
