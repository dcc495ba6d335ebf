"""``GET /plans/{plan_id}/plot.svg`` and ``.png``: a stored plan drawn (``service.plot``)."""

from __future__ import annotations

from typing import Annotated
from uuid import UUID

import anyio.to_thread
from fastapi import APIRouter, Path, Response

from service.api.deps import ReadAccess, StoreDep
from service.api.responses import problems, stored_model_or_404
from service.plot import PlotFormat, render_plan

__all__ = ["router"]

router = APIRouter(tags=["plans"])

PlanId = Annotated[UUID, Path(description="The plan_id of a stored plan")]

_MEDIA: dict[PlotFormat, str] = {"svg": "image/svg+xml", "png": "image/png"}


async def _plot(store: StoreDep, plan_id: UUID, fmt: PlotFormat) -> Response:
    stored = await stored_model_or_404(store.get, plan_id, f"no plan {plan_id}")
    image = await anyio.to_thread.run_sync(render_plan, stored, fmt)
    return Response(image, media_type=_MEDIA[fmt], headers={"Cache-Control": "max-age=3600"})


def _doc(media: str) -> dict[int | str, dict[str, object]]:
    return {
        200: {
            "description": "The picture: top view and side view of the plan",
            "content": {media: {"schema": {"type": "string", "format": "binary"}}},
        },
        **problems(401, 404, 422, 503),
    }


@router.get(
    "/plans/{plan_id}/plot.svg",
    summary="A stored plan drawn, as SVG",
    response_class=Response,
    responses=_doc("image/svg+xml"),
)
async def get_plan_plot_svg(plan_id: PlanId, store: StoreDep, _auth: ReadAccess) -> Response:
    """Top view (FAPs, feasible slice, separation discs, candidate and flown loops, Pc, scale and
    north) and side view (the FAPs' spheres cut by the east-west plane through Pc)."""
    return await _plot(store, plan_id, "svg")


@router.get(
    "/plans/{plan_id}/plot.png",
    summary="A stored plan drawn, as PNG",
    response_class=Response,
    responses=_doc("image/png"),
)
async def get_plan_plot_png(plan_id: PlanId, store: StoreDep, _auth: ReadAccess) -> Response:
    """The picture of `plot.svg` as a PNG."""
    return await _plot(store, plan_id, "png")
