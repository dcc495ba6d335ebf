"""SIGKILL the station in the middle of a stream of ``POST /plan``, start it again on the same
directory: every plan it answered 201 is there, byte for byte, the versions have no hole, and
the next plan takes the next version. (SQLite in WAL mode with ``synchronous = NORMAL`` loses
nothing to a process crash: what was committed is in the WAL file, only an OS crash could
drop the last transactions.)"""

from __future__ import annotations

import signal
import sqlite3
import threading
from pathlib import Path

import httpx

from clients.launch import Station
from service.contract import StoredPlan
from tests.service.contract import TOKEN, vec_a

ENV = {"EREP_API_TOKEN": TOKEN, "EREP_ZENOH_ENABLED": "false"}
AUTH = {"Authorization": f"Bearer {TOKEN}"}
NET = "crash"


def test_a_killed_station_keeps_every_answered_plan(tmp_path: Path) -> None:
    data_dir = tmp_path / "data"
    answered: list[StoredPlan] = []
    lock = threading.Lock()
    enough = threading.Event()

    with Station(data_dir, env=ENV) as station:

        def client() -> None:
            with httpx.Client(base_url=station.url, timeout=10.0) as http:
                for _ in range(200):  # bounded: the kill normally comes long before
                    try:
                        response = http.post("/plan", json=vec_a(NET), headers=AUTH)
                    except httpx.TransportError:
                        return  # the station is gone
                    if response.status_code != 201:
                        continue  # 503 planner-busy: send the next one
                    with lock:
                        answered.append(StoredPlan.model_validate_json(response.content))
                        if len(answered) >= 20:
                            enough.set()

        threads = [threading.Thread(target=client) for _ in range(4)]
        for thread in threads:
            thread.start()
        assert enough.wait(60), "20 plans were not answered within 60 s"
        assert station.proc is not None
        station.proc.send_signal(signal.SIGKILL)  # mid-stream: other requests are in flight
        for thread in threads:
            thread.join(30)

    db = data_dir / "erep.sqlite3"
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"

    with Station(data_dir, env=ENV) as station, httpx.Client(base_url=station.url) as http:
        for plan in answered:
            again = http.get(f"/plans/{plan.plan_id}")
            assert again.status_code == 200, again.text
            assert StoredPlan.model_validate_json(again.content) == plan
        versions: list[int] = []
        while True:  # every page of versions
            page = http.get(f"/networks/{NET}/plans", params={"offset": len(versions)}).json()
            versions += [item["version"] for item in page["items"]]
            if not page["items"]:
                break
        versions.sort()
        # answered ones, and perhaps some stored whose answer the kill cut off: no hole
        assert versions == list(range(1, len(versions) + 1))
        assert len(versions) >= len(answered)
        assert {p.version for p in answered} <= set(versions)
        following = http.post("/plan", json=vec_a(NET), headers=AUTH)
        assert following.status_code == 201, following.text
        assert following.json()["version"] == len(versions) + 1
