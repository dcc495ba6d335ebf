"""Dependencies of the routes, as ``Annotated`` aliases: settings, store, bus, auth, JSON bodies."""

from __future__ import annotations

from email.message import Message
from typing import Annotated, Protocol

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials

from service.auth import bearer, check_token
from service.contract import BusStatus, StoredPlan
from service.core.config import Settings
from service.enrolment import UavKeys
from service.errors import PubSubUnavailableError, UnsupportedMediaTypeError
from service.planning import Planner
from service.pubsub import PlanBus
from service.store import PlanStore

__all__ = [
    "Bus",
    "JsonBody",
    "LiveBus",
    "PlanBusLike",
    "PlannerDep",
    "ReadAccess",
    "SettingsDep",
    "StoreDep",
    "UavKeysDep",
    "WriteAccess",
]


class PlanBusLike(Protocol):
    """What the routes use of the Zenoh ``PlanBus`` (service/pubsub.py)."""

    def publish(self, stored: StoredPlan, payload: str | None = None) -> None: ...
    def status(self) -> BusStatus: ...
    def recheck_token(self, network_id: str, uav_id: str) -> None: ...


async def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


async def get_store(request: Request) -> PlanStore:
    store: PlanStore = request.app.state.store
    return store


async def get_bus(request: Request) -> PlanBusLike | None:
    bus: PlanBusLike | None = getattr(request.app.state, "plan_bus", None)
    return bus


async def get_uav_keys(request: Request) -> UavKeys:
    keys: UavKeys = request.app.state.uav_keys
    return keys


async def get_planner(request: Request) -> Planner:
    planner: Planner = request.app.state.planner
    return planner


async def get_live_bus(request: Request) -> PlanBus:
    """The app's ``PlanBus`` with an open session, or 503 ``pubsub-unavailable``."""
    bus = getattr(request.app.state, "plan_bus", None)
    if not isinstance(bus, PlanBus) or bus.session is None:
        raise PubSubUnavailableError(
            "the station has no Zenoh session (Zenoh is disabled): UAV presence is unknown"
        )
    return bus


SettingsDep = Annotated[Settings, Depends(get_settings)]
PlannerDep = Annotated[Planner, Depends(get_planner)]
StoreDep = Annotated[PlanStore, Depends(get_store)]
Bus = Annotated[PlanBusLike | None, Depends(get_bus)]
LiveBus = Annotated[PlanBus, Depends(get_live_bus)]
UavKeysDep = Annotated[UavKeys, Depends(get_uav_keys)]


async def require_write_token(
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
) -> None:
    """Writes need the bearer token whenever the station has one."""
    check_token(settings, credentials)


async def require_read_token(request: Request, settings: SettingsDep) -> None:
    """Reads need the bearer token only when ``EREP_READ_REQUIRES_TOKEN=true``."""
    if settings.read_requires_token:
        check_token(settings, await bearer(request))


async def require_json_body(request: Request) -> None:
    """Refuse a body that does not say it is JSON (``application/json`` or ``*/*+json``)."""
    content_type = request.headers.get("content-type")
    if content_type is None:
        raise UnsupportedMediaTypeError("the body has no Content-Type; send it as application/json")
    message = Message()
    message["content-type"] = content_type
    subtype = message.get_content_subtype()
    if message.get_content_maintype() != "application" or not (
        subtype == "json" or subtype.endswith("+json")
    ):
        raise UnsupportedMediaTypeError(
            f"Content-Type {content_type[:100]!r} is not JSON; send the body as application/json"
        )


WriteAccess = Annotated[None, Depends(require_write_token)]
ReadAccess = Annotated[None, Depends(require_read_token)]
JsonBody = Annotated[None, Depends(require_json_body)]
