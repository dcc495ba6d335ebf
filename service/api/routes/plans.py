"""``POST /plan`` (plan and store a new version), ``GET /plans/{plan_id}``, its request and the
UAVs that fly it."""

from __future__ import annotations

from typing import Annotated
from uuid import UUID

import anyio.to_thread
from fastapi import APIRouter, Path, Query, Request, Response, status

from erep_engine.errors import InvalidRequestError
from erep_engine.schema import Plan, PlanRequest
from service.admission import admission_of
from service.api.deps import (
    Bus,
    JsonBody,
    LiveBus,
    PlannerDep,
    ReadAccess,
    SettingsDep,
    StoreDep,
    WriteAccess,
)
from service.api.responses import problems, stored_model_or_404, stored_or_404
from service.contract import PlanUavs, Problem, StoredPlan

__all__ = ["router"]

router = APIRouter(tags=["plans"])

PlanId = Annotated[UUID, Path(description="The plan_id of a stored plan")]


@router.post(
    "/plan",
    status_code=status.HTTP_201_CREATED,
    response_model=StoredPlan,
    summary="Plan a relay loop and store it as the network's next version",
    response_description="The stored plan; its URL is in the Location header",
    responses={
        200: {"model": Plan, "description": "dry_run=true: the plan, not stored"},
        201: {
            "headers": {
                "Location": {
                    "description": "Path of the stored plan: /plans/{plan_id}",
                    "required": True,
                    "schema": {"type": "string"},
                }
            }
        },
        **problems(401, 408, 413, 415, 422, 503),
    },
)
async def create_plan(
    body: PlanRequest,
    request: Request,
    settings: SettingsDep,
    store: StoreDep,
    planner: PlannerDep,
    bus: Bus,
    _auth: WriteAccess,
    _json: JsonBody,
    dry_run: Annotated[
        bool, Query(description="Plan and answer, but store and push nothing")
    ] = False,
) -> Response:
    """Run the EREP planner (the article's Algorithm 1) on the request.

    The plan is stored as version 1, 2, 3... of its `network_id` (never reused), pushed to the
    network's UAVs over Zenoh, and returned with `201 Created` and a `Location` header. Planning
    runs in worker processes (EREP_PLAN_WORKERS): a large request does not stall other clients.
    """
    if len(body.faps) > settings.max_faps:
        message = (
            f"{len(body.faps)} FAPs in the request; at most {settings.max_faps} are allowed "
            "(EREP_MAX_FAPS)"
        )
        raise InvalidRequestError(
            message, errors=[{"loc": ["body", "faps"], "msg": message, "type": "too_long"}]
        )
    planned = await planner.plan(body, admission_of(request.scope))
    if dry_run:
        return Response(planned.model_dump_json(), media_type="application/json")
    stored = await anyio.to_thread.run_sync(store.add, body, planned)
    payload = stored.model_dump_json()  # one serialisation for the answer and the push
    if bus is not None:
        bus.publish(stored, payload)
    location = f"{request.scope.get('root_path', '')}/plans/{stored.plan_id}"
    return Response(
        payload,
        status_code=status.HTTP_201_CREATED,
        media_type="application/json",
        headers={"Location": location},
    )


@router.get(
    "/plans/{plan_id}",
    response_model=StoredPlan,
    summary="A stored plan",
    responses=problems(401, 404, 422, 503),
)
async def get_plan(plan_id: PlanId, store: StoreDep, _auth: ReadAccess) -> Response:
    """The plan stored under `plan_id`, the same JSON that was pushed to the UAVs."""
    return await stored_or_404(store.get, plan_id, f"no plan {plan_id}")


@router.get(
    "/plans/{plan_id}/request",
    response_model=PlanRequest,
    summary="The request a stored plan was planned from",
    responses=problems(401, 404, 422, 503),
)
async def get_plan_request(plan_id: PlanId, store: StoreDep, _auth: ReadAccess) -> Response:
    """The `PlanRequest` of a stored plan: posting it again plans the same loop."""
    return await stored_or_404(store.get_request, plan_id, f"no plan {plan_id}")


@router.get(
    "/plans/{plan_id}/uavs",
    response_model=PlanUavs,
    summary="Which live UAVs fly this plan's version",
    responses={
        **problems(401, 404, 422),
        503: {
            "model": Problem,
            "description": "No Zenoh session (`pubsub-unavailable`), or the store cannot read "
            "(`store-unavailable`)",
        },
    },
)
async def get_plan_uavs(
    plan_id: PlanId, store: StoreDep, bus: LiveBus, _auth: ReadAccess
) -> PlanUavs:
    """Each live UAV of the plan's network (as `GET /networks/{id}/uavs` lists them) and where
    it stands with this version, from its signed acknowledgements: `flying` it, `refused` it
    (with the reason), `behind` (an older version or none yet) or `ahead` (a newer one)."""
    stored = await stored_model_or_404(store.get, plan_id, f"no plan {plan_id}")
    return PlanUavs.of(stored, bus.uavs(stored.network_id))
