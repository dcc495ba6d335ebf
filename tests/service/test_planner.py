"""Planning off the event loop: worker processes, errors across them, a worker that dies."""

from __future__ import annotations

import os
import signal
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import anyio
import httpx
import numpy as np
import pytest
from anyio.from_thread import start_blocking_portal

from clients.launch import Station
from erep_engine.errors import DemandExceedsFairShareError, InfeasibleError
from erep_engine.planner import plan
from erep_engine.schema import PlanRequest
from service.main import create_app
from service.planning import Planner
from tests.service.contract import TOKEN, PortalTransport, conforms, station_settings, vec_a
from tests.service.test_contract import assert_problem

AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _request(**fap3: object) -> PlanRequest:
    body = vec_a("workers")
    body["faps"][2].update(fap3)
    return PlanRequest.model_validate(body)


@pytest.mark.parametrize("workers", [0, 2])
def test_planner_gives_the_engines_plan_and_errors(workers: int):
    async def scenario() -> None:
        planner = Planner(workers=workers, max_concurrent=4)
        await planner.start()
        async with anyio.create_task_group() as tg:
            for _ in range(4):
                tg.start_soon(planner.plan, _request())
        assert await planner.plan(_request()) == plan(_request())
        with pytest.raises(DemandExceedsFairShareError, match="fap-3"):
            await planner.plan(_request(demand_mbps=300))
        with pytest.raises(InfeasibleError):
            await planner.plan(_request(position={"x": 400, "y": 0, "z": 10}))

    anyio.run(scenario)


def _kill(pid: int) -> None:
    os.kill(pid, signal.SIGKILL)
    deadline = time.monotonic() + 10
    while not _is_zombie(pid) and Path(f"/proc/{pid}").exists() and time.monotonic() < deadline:
        time.sleep(0.02)


def _cpu_ticks(pid: int) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime


def _planning(pid: int, timeout: float = 20.0) -> bool:
    """Whether process ``pid`` starts spending CPU (it took a plan) within ``timeout`` s."""
    before = _cpu_ticks(pid)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        time.sleep(0.1)
        if _cpu_ticks(pid) > before + 5:  # 50 ms of CPU: a plan, not an idle read
            return True
    return False


def test_a_killed_worker_is_replaced_and_a_plan_it_was_on_gives_503(tmp_path: Path):
    app = create_app(station_settings(tmp_path, plan_workers=1))
    with (
        start_blocking_portal() as portal,
        portal.wrap_async_context_manager(app.router.lifespan_context(app)),
        httpx.Client(transport=PortalTransport(portal, app), base_url="http://t") as api,
    ):
        assert api.post("/plan", json=vec_a("w"), headers=AUTH).json()["version"] == 1
        planner_status = api.get("/readyz").json()["planner"]
        assert (planner_status["mode"], planner_status["workers"]) == ("processes", 1)
        (idle,) = app.state.planner.worker_pids()
        _kill(idle)  # killed while idle: at most the next request learns it (503), then it plans
        first = conforms(api.post("/plan", json=vec_a("w"), headers=AUTH))
        if first.status_code != 201:
            assert_problem(first, 503, "planner-unavailable")
            first = api.post("/plan", json=vec_a("w"), headers=AUTH)
        assert first.json()["version"] == 2  # a refused request used no version number
        (busy,) = app.state.planner.worker_pids()
        assert busy != idle

        answers: list[httpx.Response] = []
        with ThreadPoolExecutor(1) as pool:
            slow = pool.submit(lambda: api.post("/plan", json=SLOW, headers=AUTH))
            assert _planning(busy), "the worker never started on the slow plan"
            _kill(busy)
            answers.append(slow.result(timeout=30))
        problem = assert_problem(conforms(answers[0]), 503, "planner-unavailable")
        assert "retry" in problem["detail"]
        retried = api.post("/plan", json=vec_a("w"), headers=AUTH)
        assert retried.status_code == 201, retried.text
        assert retried.json()["version"] == 3
        assert api.get("/readyz").json()["planner"]["workers_replaced"] >= 1


# A request the engine needs seconds for, whatever engine speed-ups come: SPEC vec-a on a 0.17 m
# grid at 20 dBm (about 280 million point-FAP tests, within the grid guard of 300 million; about
# 1.5 s on the project's machine).
SLOW = {
    "network_id": "slow",
    "faps": [
        {"id": f"fap-{i + 1}", "position": {"x": x, "y": y, "z": z}, "demand_mbps": 100}
        for i, (x, y, z) in enumerate([(0, 0, 10), (20, 0, 10), (10, 15, 12)])
    ],
    "options": {
        "geometry": "grid",
        "grid_step_m": 0.17,
        "tx_power": {"policy": "fixed", "dbm": 20},
        "min_separation_m": 0,
    },
}


@pytest.mark.parametrize("workers", [1, 0])
def test_a_plan_past_the_timeout_is_stopped_with_503(tmp_path: Path, workers: int):
    app = create_app(station_settings(tmp_path, plan_workers=workers, plan_timeout_s=0.3))
    with (
        start_blocking_portal() as portal,
        portal.wrap_async_context_manager(app.router.lifespan_context(app)),
        httpx.Client(transport=PortalTransport(portal, app), base_url="http://t") as api,
    ):
        pids = app.state.planner.worker_pids()
        response = conforms(api.post("/plan", json=SLOW, headers=AUTH))
        problem = assert_problem(response, 503, "plan-timeout")
        assert "0.3 s" in problem["detail"] and "EREP_PLAN_TIMEOUT_S" in problem["detail"]
        assert api.get("/networks/slow/plans").status_code == 404
        status = api.get("/readyz").json()["planner"]
        assert status["timeouts"] == 1
        if workers:  # the worker was killed (the core is free again) and replaced
            assert status["workers_replaced"] == 1
            assert app.state.planner.worker_pids() != pids
            assert not Path(f"/proc/{pids[0]}").exists() or _is_zombie(pids[0])
        # a cheap plan still fits in 0.3 s (in threads, the abandoned one still runs beside it)
        cheap = vec_a("after", energy_model="article", loop="erep")
        assert api.post("/plan", json=cheap, headers=AUTH).status_code == 201


def _is_zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def packed_request(n_faps: int = 256) -> dict[str, object]:
    """``n_faps`` FAPs packed in a 10 x 10 x 5 m box, 1 Mbit/s each (the limit EREP_MAX_FAPS)."""
    rng = np.random.default_rng(256)
    points = rng.uniform([0, 0, 10], [10, 10, 15], size=(n_faps, 3))
    return {
        "network_id": "packed",
        "faps": [
            {
                "id": f"fap-{i}",
                "position": {"x": float(x), "y": float(y), "z": float(z)},
                "demand_mbps": 1,
            }
            for i, (x, y, z) in enumerate(points)
        ],
        "options": {"min_separation_m": 0},
    }


def test_256_packed_faps_plan_on_a_live_station_three_times(uvicorn_station: Station):
    """Before: 150-256 FAPs gave 503 "a planning worker process died" with the shipped settings
    (the hand-written pool's pipe); now they plan, every time, in worker processes."""
    body = packed_request()
    with httpx.Client(base_url=uvicorn_station.url, timeout=120.0) as api:
        assert api.get("/readyz").json()["planner"]["mode"] == "processes"
        versions = []
        for _ in range(3):
            response = conforms(api.post("/plan", json=body, headers=AUTH))
            assert response.status_code == 201, response.text
            assert len(response.json()["faps"]) == 256
            versions.append(response.json()["version"])
        assert versions == [versions[0], versions[0] + 1, versions[0] + 2]
