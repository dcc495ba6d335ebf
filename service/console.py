"""The station console's live feed: the bus's plans and telemetry fanned out to event streams.

``EventHub`` listens on the station's ``PlanBus`` (``add_listener``) and hands each plan published
and each telemetry sample to the queues of the server-sent-event streams open on that network
(``GET /networks/{network_id}/events``). Bus callbacks come from Zenoh's threads; the queues live
on the server's event loop, so each is fed with ``call_soon_threadsafe``. A slow reader's queue
drops its oldest telemetry rather than growing.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib.resources import files

from service.contract import StoredPlan, Telemetry
from service.pubsub import PlanBus

__all__ = ["ASSETS", "QUEUE_SIZE", "EventHub", "asset", "sse"]

log = logging.getLogger(__name__)

#: Events a stream may hold before its oldest are dropped.
QUEUE_SIZE = 256

#: The console's files (in the package: no CDN, works offline), by name and media type.
ASSETS = {
    "index.html": "text/html; charset=utf-8",
    "console.js": "text/javascript; charset=utf-8",
    "console.css": "text/css; charset=utf-8",
}

Event = tuple[str, str]  # (event name, JSON data)


def asset(name: str) -> bytes:
    """The bytes of one of the console's files (``ASSETS``)."""
    return (files("service") / "ui" / name).read_bytes()


def sse(event: str, data: str) -> str:
    """One server-sent event (``data`` is one line of JSON).

    >>> sse("plan", '{"version": 2}')
    'event: plan\\ndata: {"version": 2}\\n\\n'
    """
    return f"event: {event}\ndata: {data}\n\n"


def _offer(queue: asyncio.Queue[Event], event: Event) -> None:
    if queue.full():
        with contextlib.suppress(asyncio.QueueEmpty):
            queue.get_nowait()  # drop the oldest
    queue.put_nowait(event)


class EventHub:
    """Per network, the queues of the open event streams, fed by one bus listener."""

    def __init__(self, bus: PlanBus) -> None:
        self._lock = threading.Lock()
        self._streams: dict[str, set[tuple[asyncio.AbstractEventLoop, asyncio.Queue[Event]]]] = {}
        self._bus = bus
        bus.add_listener(self._on_bus)

    def close(self) -> None:
        self._bus.remove_listener(self._on_bus)

    def _on_bus(self, kind: str, message: StoredPlan | Telemetry) -> None:
        with self._lock:
            streams = list(self._streams.get(message.network_id, ()))
        if not streams:
            return
        event = (kind, message.model_dump_json())
        for loop, queue in streams:
            try:
                loop.call_soon_threadsafe(_offer, queue, event)
            except RuntimeError:  # the loop is closed: the stream is going away
                log.debug("event for a closed loop dropped")

    @asynccontextmanager
    async def subscribe(self, network_id: str) -> AsyncIterator[asyncio.Queue[Event]]:
        """A queue of the network's events while the context is open."""
        entry = (asyncio.get_running_loop(), asyncio.Queue[Event](maxsize=QUEUE_SIZE))
        with self._lock:
            self._streams.setdefault(network_id, set()).add(entry)
        try:
            yield entry[1]
        finally:
            with self._lock:
                streams = self._streams.get(network_id, set())
                streams.discard(entry)
                if not streams:
                    self._streams.pop(network_id, None)
