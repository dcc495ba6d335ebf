"""``erep serve``: run the central station under uvicorn.

Registered on the ``erep`` command through the ``erep.cli`` entry point group. Settings come from
``EREP_*`` variables (``docs/service.md``); ``--host`` and ``--port`` override ``EREP_HOST`` and
``EREP_PORT``. The station refuses to listen beyond loopback without ``EREP_API_TOKEN``.
"""

from __future__ import annotations

import argparse
import logging
import sys
from typing import Any

from pydantic import ValidationError

from erep_engine.errors import describe_errors, field_errors

__all__ = ["register", "serve"]

log = logging.getLogger(__name__)

EXIT_CONFIG = 2


def register(subparsers: Any) -> None:
    """Add ``serve`` to the ``erep`` command's subparsers."""
    parser = subparsers.add_parser(
        "serve",
        help="run the central station (REST API, plan store, Zenoh push)",
        description="Run the EREP central station under uvicorn. Settings: EREP_* variables.",
    )
    parser.add_argument("--host", help="address to bind (default EREP_HOST or 127.0.0.1)")
    parser.add_argument("--port", type=int, help="port to bind (default EREP_PORT or 8000)")
    parser.set_defaults(func=serve, log_level=logging.INFO)


def _fail(message: str, code: int = EXIT_CONFIG) -> int:
    print(f"erep serve: {' '.join(message.split())}", file=sys.stderr)
    return code


def serve(args: argparse.Namespace) -> int:
    """Check the settings and the store, then run uvicorn until interrupted."""
    import uvicorn

    from service.core.config import Settings, is_loopback
    from service.errors import StationStartError, StoreUnavailableError
    from service.main import create_app, open_bus
    from service.store import PlanStore

    overrides = {k: v for k, v in (("host", args.host), ("port", args.port)) if v is not None}
    try:
        settings = Settings(**overrides)
    except ValidationError as exc:
        return _fail(f"bad settings: {describe_errors(field_errors(exc.errors()))}")
    if settings.token() is None and not is_loopback(settings.host):
        return _fail(
            f"refusing to listen on {settings.host}, beyond loopback, without a token: "
            "set EREP_API_TOKEN (or bind 127.0.0.1)"
        )
    logging.getLogger().setLevel(settings.log_level.upper())  # EREP_LOG_LEVEL wins
    try:  # what would make the lifespan fail, said here in one line, not as uvicorn's traceback
        with PlanStore(settings.db_path, busy_timeout_ms=settings.store_busy_timeout_ms):
            pass
        bus = open_bus(settings, store=None)
        if bus is not None:
            bus.close()
    except (StoreUnavailableError, StationStartError) as exc:
        return _fail(str(exc), 1)
    log.info(
        "station: HTTP on http://%s:%d, data in %s, Zenoh %s",
        settings.host,
        settings.port,
        settings.data_dir.resolve(),
        f"{settings.zenoh_mode} listening on {', '.join(settings.zenoh_listen)}"
        if settings.zenoh_enabled
        else "disabled (plans are not pushed)",
    )
    try:
        uvicorn.run(
            create_app(settings),
            host=settings.host,
            port=settings.port,
            log_level=settings.log_level,
            access_log=settings.access_log,
            server_header=False,
            # On SIGINT/SIGTERM, requests in progress get the time of a plan to finish.
            timeout_graceful_shutdown=int(settings.plan_timeout_s) + 5,
        )
    except SystemExit as exc:  # uvicorn's startup failures (port in use...), logged by uvicorn
        if exc.code not in (0, None):
            print(
                f"erep serve: the station did not start (uvicorn exit code {exc.code})",
                file=sys.stderr,
            )
            return 1
    return 0
