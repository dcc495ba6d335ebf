"""The central station's FastAPI app: ``create_app(settings)``.

The lifespan opens the plan store (and creates its schema), starts the planner's worker processes
(``service.planning``) and, when ``zenoh_enabled``, the Zenoh ``PlanBus`` that pushes every stored
plan to the UAVs; all close on shutdown, in reverse order. Errors are problem+json
(``service.errors``); bodies over the limit are refused before any route (``service.limits``).
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import anyio
import swagger_ui_bundle
import zenoh
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
from fastapi import FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.routing import APIRoute
from fastapi.staticfiles import StaticFiles

from erep_engine import __version__
from service.admission import AdmissionMiddleware
from service.api.problems import install_error_handlers
from service.api.routes import (
    console,
    enrolment,
    health,
    mission,
    networks,
    plans,
    plot,
    station,
    uavs,
)
from service.contract.signing import KeyFileError, fingerprint, load_or_create_private_key
from service.core.config import Settings, is_loopback
from service.enrolment import UavKeys
from service.errors import BusConfigError, InsecureTransportError, StationStartError
from service.fleet import Fleet
from service.heap import freeze_start_up_objects
from service.limits import BodyLimitMiddleware
from service.openapi_doc import customise_openapi
from service.planning import Planner
from service.pubsub import PlanBus
from service.store import PlanStore

__all__ = [
    "app_from_env",
    "check_transport",
    "create_app",
    "load_signing_key",
    "open_bus",
    "plaintext_endpoints",
]

log = logging.getLogger(__name__)

DESCRIPTION = """\
The EREP central station: plans the energy-aware relay loop of a flying network (Rodrigues et
al., *Energy-aware Relay Positioning in Flying Networks*), stores every plan as a numbered
version of its network and pushes it to the network's UAVs over Zenoh
(`erep/<network_id>/plan`).

Errors are RFC 9457 `application/problem+json` documents whose `type` is
`urn:erep:problem:<code>`. Writes need `Authorization: Bearer <token>` when the station has a
token (EREP_API_TOKEN).
"""


def _operation_id(route: APIRoute) -> str:
    """Stable operationIds: the route function's name (``create_plan``, ``get_plan``...)."""
    return route.name


#: Zenoh transports that encrypt: everything else on a non-loopback address is plaintext.
_ENCRYPTED = ("tls/", "quic/")
#: Local-only transports (no address another machine reaches).
_LOCAL = ("unixsock-stream/", "unixpipe/", "vsock/")


def plaintext_endpoints(endpoints: list[str]) -> list[str]:
    """The endpoints that would carry plans unencrypted beyond this machine.

    >>> plaintext_endpoints(["tcp/127.0.0.1:7447", "tcp/0.0.0.0:7447", "tls/0.0.0.0:7448"])
    ['tcp/0.0.0.0:7447']
    """
    found = []
    for endpoint in endpoints:
        if endpoint.startswith(_ENCRYPTED) or endpoint.startswith(_LOCAL):
            continue
        address = endpoint.split("/", 1)[-1].split("#", 1)[0].split("?", 1)[0]
        host = address.rsplit(":", 1)[0] if ":" in address else address
        if not is_loopback(host):
            found.append(endpoint)
    return found


def check_transport(settings: Settings, listen: list[str]) -> None:
    """``InsecureTransportError`` when the station would listen for Zenoh beyond loopback
    without TLS, unless ``EREP_ZENOH_ALLOW_PLAINTEXT=true``.

    Each endpoint is judged on its own: the TLS files (``EREP_ZENOH_TLS_*``) cover the ``tls/``
    endpoints only, so a ``tcp/0.0.0.0`` listener next to a ``tls/`` one is refused as well.
    """
    exposed = plaintext_endpoints(listen)
    if exposed and not settings.zenoh_allow_plaintext:
        covered = (
            "; the TLS files apply to tls/ endpoints only"
            if settings.zenoh_tls_cert is not None
            else ""
        )
        raise InsecureTransportError(
            f"refusing to listen for Zenoh on {', '.join(exposed)}, beyond loopback, without "
            f"TLS{covered}: anyone on the network could read and forge plans; set "
            "EREP_ZENOH_TLS_CERT, EREP_ZENOH_TLS_KEY (and EREP_ZENOH_TLS_CA) with tls/ "
            "endpoints, or EREP_ZENOH_ALLOW_PLAINTEXT=true"
        )


def load_signing_key(settings: Settings) -> Ed25519PrivateKey:
    """The station's plan-signing key, created (mode 0600) on first start; only its fingerprint
    is ever logged."""
    path = settings.key_path
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        key, created = load_or_create_private_key(path)
    except (OSError, KeyFileError) as exc:
        raise StationStartError(f"the plan-signing key cannot be used: {exc}") from exc
    log.info(
        "plan-signing key %s %s (%s)",
        "created in" if created else "loaded from",
        path,
        fingerprint(key),
    )
    return key


def open_bus(
    settings: Settings,
    store: PlanStore | None,
    *,
    signer: Ed25519PrivateKey | None = None,
    fleet: Fleet | None = None,
) -> PlanBus | None:
    """The station's Zenoh session, open; ``StationStartError`` naming the endpoints if it cannot
    open: a station that cannot push plans must not answer ``201`` as if it could."""
    if not settings.zenoh_enabled:
        return None
    bus = PlanBus.from_settings(
        settings, latest=None if store is None else store.latest, signer=signer, fleet=fleet
    )
    try:  # before the transport check: without the file, ``listen`` would be Zenoh's default
        bus.check_config()
    except BusConfigError as exc:
        raise StationStartError(
            f"{exc}; fix the file, or unset EREP_ZENOH_CONFIG_FILE to use the EREP_ZENOH_* settings"
        ) from exc
    check_transport(settings, bus.listen)
    try:
        bus.start()
    except (zenoh.ZError, OSError) as exc:
        where = (
            f"config file {settings.zenoh_config_file}"
            if settings.zenoh_config_file
            else f"listen {', '.join(settings.zenoh_listen) or '(none)'}"
            + (f", connect {', '.join(settings.zenoh_connect)}" if settings.zenoh_connect else "")
        )
        raise StationStartError(
            f"the Zenoh session cannot open ({where}): {exc}; free the endpoint, set "
            "EREP_ZENOH_LISTEN to another one, or EREP_ZENOH_ENABLED=false to plan without pushing"
        ) from exc
    log.info("zenoh %s session open: listen %s", settings.zenoh_mode, settings.zenoh_listen)
    return bus


#: Swagger UI's assets, from the ``swagger-ui-bundle`` package: ``/docs`` works offline.
_SWAGGER_ASSETS = "/docs-assets"


def _offline_docs(app: FastAPI) -> None:
    app.mount(
        _SWAGGER_ASSETS, StaticFiles(directory=swagger_ui_bundle.swagger_ui_path), name="docs"
    )

    @app.get("/docs", include_in_schema=False)
    async def swagger_ui() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url or "/openapi.json",
            title=f"{app.title} - API",
            swagger_js_url=f"{_SWAGGER_ASSETS}/swagger-ui-bundle.js",
            swagger_css_url=f"{_SWAGGER_ASSETS}/swagger-ui.css",
            swagger_favicon_url=f"{_SWAGGER_ASSETS}/favicon-32x32.png",
        )


def create_app(settings: Settings | None = None) -> FastAPI:
    """The station app. Nothing is opened until the lifespan starts."""
    settings = settings if settings is not None else Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = PlanStore(settings.db_path, busy_timeout_ms=settings.store_busy_timeout_ms)
        await anyio.to_thread.run_sync(store.open)
        app.state.store = store
        signer = await anyio.to_thread.run_sync(load_signing_key, settings)
        app.state.signing_key = signer.public_key()
        keys = UavKeys(settings.db_path, max_per_network=settings.max_uavs_per_network)
        await anyio.to_thread.run_sync(keys.open)
        app.state.uav_keys = keys
        fleet = Fleet(
            keys.key, max_per_network=settings.max_uavs_per_network, stale_s=settings.uav_stale_s
        )
        planner = Planner(
            settings.plan_workers,
            settings.max_concurrent_plans,
            settings.plan_timeout_s,
            max_queued=settings.max_queued_plans,
        )
        try:
            await planner.start()
            app.state.planner = planner

            def _open() -> PlanBus | None:
                return open_bus(settings, store, signer=signer, fleet=fleet)

            bus = await anyio.to_thread.run_sync(_open)
            app.state.plan_bus = bus
            log.debug("start-up objects frozen: %d", freeze_start_up_objects())
            try:
                yield
            finally:
                if bus is not None:
                    await anyio.to_thread.run_sync(bus.close)
                app.state.plan_bus = None
        finally:
            await anyio.to_thread.run_sync(keys.close)
            await anyio.to_thread.run_sync(store.close)

    app = FastAPI(
        title="EREP central station",
        version=__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
        generate_unique_id_function=_operation_id,
        docs_url=None,
        redoc_url=None,
        openapi_tags=[
            {"name": "plans", "description": "Plan a relay loop; read stored plans"},
            {"name": "networks", "description": "Networks and their plan versions"},
            {"name": "uavs", "description": "Live UAVs of a network (Zenoh liveliness)"},
            {"name": "trust", "description": "The station's signing key; enrolled UAV keys"},
            {"name": "health", "description": "Liveness and readiness probes"},
        ],
    )
    app.state.settings = settings
    app.state.plan_bus = None
    install_error_handlers(app)
    app.add_middleware(
        BodyLimitMiddleware, max_bytes=settings.max_body_bytes, timeout_s=settings.body_timeout_s
    )
    app.add_middleware(AdmissionMiddleware)  # outermost: refuses before any body is read
    for module in (plans, mission, plot, networks, uavs, enrolment, station, console, health):
        app.include_router(module.router)
    _offline_docs(app)
    customise_openapi(app)
    return app


def app_from_env() -> FastAPI:
    """Factory for ``uvicorn --factory service.main:app_from_env``: settings from ``EREP_*``."""
    return create_app(Settings())
