"""``PUT`` and ``DELETE /networks/{network_id}/uavs/{uav_id}/key``: enrol and revoke UAV keys.

The station lists a UAV and takes its acks only while its telemetry is signed by the key enrolled
here (``service.enrolment``, ``service.fleet``).
"""

from __future__ import annotations

from typing import Annotated

import anyio.to_thread
from fastapi import APIRouter, Path, Response, status

from erep_engine.schema import ID_PATTERN
from service.api.deps import Bus, JsonBody, UavKeysDep, WriteAccess
from service.api.responses import problems
from service.contract import EnrolledUav, UavKeyIn
from service.errors import NotFoundError

__all__ = ["router"]

router = APIRouter(tags=["trust"])

NetworkId = Annotated[
    str, Path(pattern=ID_PATTERN, description="The network_id of plan requests", examples=["demo"])
]
UavId = Annotated[
    str, Path(pattern=ID_PATTERN, description="The UAV's id (erep agent --uav)", examples=["r1"])
]


@router.put(
    "/networks/{network_id}/uavs/{uav_id}/key",
    response_model=EnrolledUav,
    status_code=status.HTTP_200_OK,
    summary="Enrol a UAV (or change its key)",
    responses={
        201: {"model": EnrolledUav, "description": "Enrolled for the first time"},
        **problems(401, 408, 409, 413, 415, 422, 503),
    },
)
async def enrol_uav(
    network_id: NetworkId,
    uav_id: UavId,
    body: UavKeyIn,
    keys: UavKeysDep,
    bus: Bus,
    _auth: WriteAccess,
    _json: JsonBody,
) -> Response:
    """From now on the station takes this UAV's telemetry and acks when signed by `public_key`
    (the key its agent prints at start); `201` for a new UAV, `200` for a new key. A UAV already
    flying is listed as soon as its next signed telemetry arrives."""
    enrolled, new = await anyio.to_thread.run_sync(keys.enrol, network_id, uav_id, body.public_key)
    if bus is not None:  # its token may have come, and been refused, before its key
        bus.recheck_token(network_id, uav_id)
    return Response(
        enrolled.model_dump_json(),
        status_code=status.HTTP_201_CREATED if new else status.HTTP_200_OK,
        media_type="application/json",
    )


@router.delete(
    "/networks/{network_id}/uavs/{uav_id}/key",
    status_code=status.HTTP_204_NO_CONTENT,
    response_class=Response,
    summary="Revoke a UAV's key",
    responses=problems(401, 404, 422, 503),
)
async def revoke_uav(
    network_id: NetworkId, uav_id: UavId, keys: UavKeysDep, _auth: WriteAccess
) -> Response:
    """The station no longer takes (nor lists) the UAV."""
    if not await anyio.to_thread.run_sync(keys.revoke, network_id, uav_id):
        raise NotFoundError(f"UAV {uav_id!r} of network {network_id!r} is not enrolled")
    return Response(status_code=status.HTTP_204_NO_CONTENT)
