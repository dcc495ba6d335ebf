"""Backpressure of ``POST /plan``: 32 concurrent clients against a live station (issue 11).

The same distinct feasible scenarios as ``bench_service`` (10 FAPs each), sent by ``CONCURRENCY``
asyncio clients in a closed loop for ``DURATION_S``; a client refused with 503 ``planner-busy``
waits ``BACKOFF_S`` (not the advertised ``Retry-After``, to keep the pressure on) and sends its
next request. The station runs as shipped (``EREP_MAX_QUEUED_PLANS`` default, planning in worker
processes, Zenoh on, a token).

The load generator shares this machine's 2 cores with the station, so it must be light: it is
aiohttp (a C HTTP parser), which drives 32 clients and some 400 requests/s with about 15 % of one
core. The httpx client, the project's own, took 65-80 % of a core for the same load, and the
latencies it measured were then partly its own queueing (refusals p99 about 40-70 ms against
about 8 ms here). The generator also freezes its start-up objects so that its own full garbage
collections do not pause the requests it times.

Figures: answered (201) requests per second and their latency p50/p99/max [ms], refusals (503)
and their latency p99/max [ms], anything else in ``other``, and the load generator's own CPU
(``client_cpu_pct``: one Python process, so 100 % means the latencies are partly its own).
Targets: p99 of the answered requests below 250 ms, every refusal a fast 503 (p99 below 50 ms,
with ``Retry-After``).
``python -m benchmarks.run backpressure`` writes them to ``benchmarks/results.json``.
"""

from __future__ import annotations

import asyncio
import gc
import tempfile
import time
from pathlib import Path
from typing import Any

import aiohttp

from benchmarks.bench_service import TOKEN, _percentile, scenario_pool
from clients.launch import Station

__all__ = ["run"]

CONCURRENCY = 32
DURATION_S = 20.0
BACKOFF_S = 0.05
TARGET_P99_MS = 250.0
TARGET_REFUSAL_P99_MS = 50.0


async def _load(url: str, bodies: list[bytes]) -> dict[str, Any]:
    answered: list[float] = []
    refused: list[float] = []
    other: dict[str, int] = {}
    retry_after: set[str | None] = set()
    headers = {"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json"}
    counter = iter(range(10**9))
    # the load generator's own full collections (it holds the scenario pool and the engine's
    # imports) would pause every request it times: freeze what it holds before measuring
    gc.collect()
    gc.freeze()
    connector = aiohttp.TCPConnector(limit=CONCURRENCY)
    timeout = aiohttp.ClientTimeout(total=30.0)
    async with aiohttp.ClientSession(url, connector=connector, timeout=timeout) as client:
        deadline = time.perf_counter() + DURATION_S

        async def worker() -> None:
            while time.perf_counter() < deadline:
                body = bodies[next(counter) % len(bodies)]
                started = time.perf_counter()
                async with client.post("/plan", data=body, headers=headers) as response:
                    await response.read()
                elapsed = 1000 * (time.perf_counter() - started)
                if response.status == 201:
                    answered.append(elapsed)
                elif response.status == 503:
                    refused.append(elapsed)
                    retry_after.add(response.headers.get("retry-after"))
                    await asyncio.sleep(BACKOFF_S)
                else:
                    key = str(response.status)
                    other[key] = other.get(key, 0) + 1

        started = time.perf_counter()
        cpu_started = time.process_time()
        await asyncio.gather(*(worker() for _ in range(CONCURRENCY)))
        wall = time.perf_counter() - started
        client_cpu = time.process_time() - cpu_started
    gc.unfreeze()
    return {
        "concurrency": CONCURRENCY,
        "load_generator": f"aiohttp {aiohttp.__version__}",
        "wall_s": round(wall, 2),
        "answered": len(answered),
        "answered_per_s": round(len(answered) / wall, 1),
        "answered_p50_ms": round(_percentile(answered, 50), 2),
        "answered_p99_ms": round(_percentile(answered, 99), 2),
        "answered_max_ms": round(max(answered), 2),
        "refused": len(refused),
        "refused_p99_ms": round(_percentile(refused, 99), 2) if refused else None,
        "refused_max_ms": round(max(refused), 2) if refused else None,
        "refused_retry_after": sorted(str(v) for v in retry_after),
        "other": other,
        # the load generator's own CPU over the wall time: near 100 %, it is saturated and its
        # latencies include its own queueing, not only the station's
        "client_cpu_pct": round(100 * client_cpu / wall, 1),
    }


def run() -> dict[str, Any]:
    bodies, pool = scenario_pool(600)
    env = {"EREP_API_TOKEN": TOKEN, "EREP_LOG_LEVEL": "warning", "EREP_ACCESS_LOG": "false"}
    figures: dict[str, Any] = {"scenarios": pool["feasible"]}
    with tempfile.TemporaryDirectory() as tmp, Station(Path(tmp) / "data", env=env) as station:
        figures["shipped"] = asyncio.run(_load(station.url, bodies))
    with (
        tempfile.TemporaryDirectory() as tmp,
        Station(Path(tmp) / "data", env={**env, "EREP_MAX_QUEUED_PLANS": "100000"}) as station,
    ):
        figures["unbounded_queue"] = asyncio.run(_load(station.url, bodies))
    shipped = figures["shipped"]
    figures["targets"] = {
        "answered_p99_ms": TARGET_P99_MS,
        "refused_p99_ms": TARGET_REFUSAL_P99_MS,
        "met": shipped["answered_p99_ms"] < TARGET_P99_MS
        and (shipped["refused_p99_ms"] or 0.0) < TARGET_REFUSAL_P99_MS
        and not shipped["other"],
    }
    return figures


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
