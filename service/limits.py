"""ASGI middleware that refuses request bodies over a size limit (413) or too slow (408).

The body is read here, before any route, and handed on to the app in one piece: a body over the
limit never reaches the JSON parser, whatever its ``Content-Length`` says or omits (chunked
uploads are counted as they arrive). Bodies up to the limit are buffered, which bounds memory per
request by the limit. A body that has not arrived in full ``timeout_s`` after the headers
(``EREP_BODY_TIMEOUT_S``) is answered 408 ``body-timeout`` and its connection closed: a stalled or
trickling upload cannot hold a planner's place (``service.admission`` admits ``POST /plan`` from
its headers) or a connection for longer.
"""

from __future__ import annotations

import anyio
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.api.problems import service_error_response
from service.errors import BodyTimeoutError, PayloadTooLargeError, ServiceError

__all__ = ["BodyLimitMiddleware"]

#: After the limit is crossed, at most this many further bytes are read and dropped, so that the
#: client (still sending) can read the 413; past it the connection is simply answered and closed.
_DRAIN_BYTES = 8 << 20


class BodyLimitMiddleware:
    """Answer 413 ``payload-too-large`` to any HTTP request whose body exceeds ``max_bytes``, and
    408 ``body-timeout`` to one whose body is not in within ``timeout_s``."""

    def __init__(self, app: ASGIApp, max_bytes: int, timeout_s: float = 10.0) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.timeout_s = timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        try:
            with anyio.fail_after(self.timeout_s):
                body = await self._read(scope, receive)
        except TimeoutError:
            body = BodyTimeoutError(
                f"the request body did not arrive in full within {self.timeout_s:g} s "
                "(EREP_BODY_TIMEOUT_S)"
            )
        if body is None:  # the client went away
            return
        if isinstance(body, ServiceError):
            await service_error_response(body, scope.get("path"))(scope, receive, send)
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _read(self, scope: Scope, receive: Receive) -> bytes | ServiceError | None:
        """The whole body; the refusal when it is too large; None when the client left."""
        declared = Headers(scope=scope).get("content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            if int(declared) <= self.max_bytes + _DRAIN_BYTES:
                await _drain(receive, int(declared))
            return self._too_large(f"{declared} bytes declared")
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return None
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                if message.get("more_body", False):
                    await _drain(receive, _DRAIN_BYTES)
                return self._too_large(f"more than {self.max_bytes} bytes sent")
            chunks.append(chunk)
            if not message.get("more_body", False):
                return b"".join(chunks)

    def _too_large(self, what: str) -> PayloadTooLargeError:
        return PayloadTooLargeError(
            f"the body is larger than the limit of {self.max_bytes} bytes ({what}); "
            "EREP_MAX_BODY_BYTES sets the limit",
            headers={"Connection": "close"},
        )


async def _drain(receive: Receive, budget: int) -> None:
    """Read and drop up to ``budget`` bytes of the body still being sent."""
    while budget > 0:
        message = await receive()
        if message["type"] != "http.request":
            return
        budget -= len(message.get("body", b""))
        if not message.get("more_body", False):
            return
