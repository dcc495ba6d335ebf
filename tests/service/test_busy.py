"""A full planner queue over real HTTP: a live ``erep serve`` with one place, held by a request
whose body never finishes arriving; what a plain client and the typed clients see.

Before: the typed clients raised a bare ``StationError`` on the first ``planner-busy`` refusal,
although a refused request was never read and is safe to send again.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator

import anyio
import httpx
import pytest

from clients.http import AsyncErepClient, ErepClient, StationBusyError
from clients.launch import Station
from erep_engine.schema import PlanRequest
from tests.service.contract import TOKEN, vec_a

AUTH = {"Authorization": f"Bearer {TOKEN}"}

#: A station with one planner place and no queue (and a short SQLite lock wait).
ONE_PLACE = {
    "EREP_API_TOKEN": TOKEN,
    "EREP_ZENOH_ENABLED": "false",
    "EREP_PLAN_WORKERS": "1",
    "EREP_MAX_CONCURRENT_PLANS": "1",
    "EREP_MAX_QUEUED_PLANS": "0",
    "EREP_STORE_BUSY_TIMEOUT_MS": "200",
}


@pytest.fixture(scope="module")
def one_place(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Station]:
    with Station(tmp_path_factory.mktemp("one-place"), env=ONE_PLACE) as station:
        yield station


class Holder:
    """A ``POST /plan`` that sends its headers and half its body, then waits: it holds the
    station's only place until ``release()`` sends the rest."""

    def __init__(self, station: Station, network: str) -> None:
        self.body = PlanRequest.model_validate(vec_a(network)).model_dump_json().encode()
        self.sock = socket.create_connection(("127.0.0.1", station.http_port), timeout=30)
        head = (
            f"POST /plan HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer {TOKEN}\r\n"
            f"Content-Type: application/json\r\nContent-Length: {len(self.body)}\r\n\r\n"
        ).encode()
        self.sock.sendall(head + self.body[:10])

    def release(self) -> bytes:
        self.sock.sendall(self.body[10:])
        answer = b""
        while b"\r\n\r\n" not in answer:
            answer += self.sock.recv(65536)
        self.sock.close()
        return answer


def _held(station: Station, network: str) -> Holder:
    holder = Holder(station, network)
    with httpx.Client(base_url=station.url) as http:  # held once a POST is refused
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            probe = http.post("/plan?dry_run=true", json=vec_a(network), headers=AUTH)
            if probe.status_code == 503:
                return holder
            time.sleep(0.05)
    raise AssertionError("the holder never took the station's place")


def test_a_refusal_is_a_fast_problem_with_retry_after_and_stores_nothing(
    one_place: Station,
) -> None:
    holder = _held(one_place, "busy-plain")
    with httpx.Client(base_url=one_place.url, timeout=10) as http:
        refused = http.post("/plan", json=vec_a("busy-refused"), headers=AUTH)
        ready = http.get("/readyz").json()
        assert refused.status_code == 503, refused.text
        assert refused.headers["retry-after"] == "1"
        assert refused.headers["content-type"] == "application/problem+json"
        problem = refused.json()
        assert problem["type"] == "urn:erep:problem:planner-busy"
        assert "EREP_MAX_QUEUED_PLANS=0" in problem["detail"]
        assert ready["planner"]["refused_busy"] >= 2  # the probe and this one
        assert (ready["planner"]["pending"], ready["planner"]["max_queued"]) == (1, 0)
        assert http.get("/networks/busy-refused/plans", headers=AUTH).status_code == 404
        answer = holder.release()  # the held request itself is answered as usual
        assert answer.startswith(b"HTTP/1.1 201"), answer[:200]
        assert http.get("/readyz").json()["planner"]["pending"] == 0
        versions = http.get("/networks/busy-plain/plans", headers=AUTH).json()
        assert [v["version"] for v in versions["items"]] == [1]


def test_the_typed_client_raises_busy_without_retries(one_place: Station) -> None:
    holder = _held(one_place, "busy-noretry")
    try:
        with (
            ErepClient(one_place.url, TOKEN, busy_retries=0) as client,
            pytest.raises(StationBusyError) as info,
        ):
            client.plan(PlanRequest.model_validate(vec_a("busy-noretry-2")))
    finally:
        holder.release()
    assert (info.value.status, info.value.problem_code) == (503, "planner-busy")
    assert info.value.retry_after_s == 1.0


def test_the_typed_clients_wait_retry_after_and_get_their_plan(one_place: Station) -> None:
    holder = _held(one_place, "busy-retry")
    threading.Timer(0.3, holder.release).start()  # the place frees before Retry-After ends
    started = time.monotonic()
    with ErepClient(one_place.url, TOKEN, busy_retries=3) as client:
        stored = client.plan(PlanRequest.model_validate(vec_a("busy-retry-sync")))
    waited = time.monotonic() - started
    assert stored.version == 1
    assert waited >= 1.0  # it honoured Retry-After: 1 (no upper bound: no timing assert)

    holder = _held(one_place, "busy-retry")
    threading.Timer(0.3, holder.release).start()

    async def main() -> int:
        async with AsyncErepClient(one_place.url, TOKEN, busy_retries=3) as client:
            again = await client.plan(PlanRequest.model_validate(vec_a("busy-retry-async")))
        return again.version

    assert anyio.run(main) == 1


def test_other_503s_are_not_retried(one_place: Station) -> None:
    """Only ``planner-busy`` is safe to send again: a plan the store could not write (SQLite's
    write lock held by another process) is one request and one error, not retried."""
    from clients.http import StationError
    from tests.service.test_store_failure import write_locked

    sent: list[str] = []
    with ErepClient(one_place.url, TOKEN, busy_retries=3) as client:
        client._http.event_hooks["request"].append(lambda r: sent.append(r.url.path))
        with (
            write_locked(one_place.data_dir / "erep.sqlite3"),
            pytest.raises(StationError) as info,
        ):
            client.plan(PlanRequest.model_validate(vec_a("busy-store")))
    assert (info.value.status, info.value.problem_code) == (503, "store-unavailable")
    assert not isinstance(info.value, StationBusyError)
    assert sent == ["/plan"]


def test_a_stalled_body_is_408_and_frees_its_place(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    """Before: a request with the token that sent its headers and never all of its body held a
    planner's place (and a connection) for as long as it liked."""
    env = {**ONE_PLACE, "EREP_BODY_TIMEOUT_S": "1"}
    with Station(tmp_path_factory.mktemp("stall"), env=env) as station:
        holder = Holder(station, "stalled")
        answer = b""
        while b"\r\n\r\n" not in answer or not answer.rstrip().endswith(b"}"):
            chunk = holder.sock.recv(65536)  # the station answers, and closes, by itself
            if not chunk:
                break
            answer += chunk
        holder.sock.close()
        head, _, body = answer.partition(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 408"), answer[:300]
        assert b"connection: close" in head.lower()
        problem = json.loads(body)
        assert problem["type"] == "urn:erep:problem:body-timeout"
        assert "EREP_BODY_TIMEOUT_S" in problem["detail"]
        with httpx.Client(base_url=station.url, timeout=10) as http:
            after = http.post("/plan", json=vec_a("after-stall"), headers=AUTH)
            assert after.status_code == 201, after.text  # the place is free again
            assert http.get("/networks/stalled/plans", headers=AUTH).status_code == 404
