"""Station bus and agents over real Zenoh sessions on loopback (in-process threads)."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest
import zenoh

from clients.agent import Agent, agent_zenoh_config
from service.contract import BusStatus, StoredPlan, plan_key
from service.errors import StoreUnavailableError
from service.pubsub import PlanBus, zenoh_config
from tests.agent.conftest import spec_plan, station_bus, stored, trusted_settings, wait_for

NET = "net"


@dataclass
class Running:
    agent: Agent
    stop: threading.Event
    thread: threading.Thread
    taken: list[tuple[float, int]] = field(default_factory=list)

    def version(self) -> int | None:
        plan = self.agent.sim.plan
        return plan.version if plan is not None else None

    def halt(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5.0)
        assert not self.thread.is_alive(), "agent did not stop within 5 s"


@pytest.fixture
def agents(endpoint: str) -> Iterator[list[Running]]:
    running: list[Running] = []
    yield running
    for r in running:
        r.halt()


def start_agent(
    running: list[Running],
    endpoint: str,
    uav: str = "relay-1",
    mode: str = "erep",
    resync_s: float = 10.0,
    battery_wh: float | None = None,
) -> Running:
    settings = trusted_settings(
        NET,
        uav,
        mode="erep" if mode == "erep" else "hover",
        speedup=100.0,
        telemetry_hz=50.0,
        query_timeout_s=0.5,
        resync_s=resync_s,
        connect=[endpoint],
        battery_wh=battery_wh,
    )
    taken: list[tuple[float, int]] = []
    agent = Agent(
        agent_zenoh_config([endpoint]),
        settings,
        on_plan=lambda p: taken.append((time.monotonic(), p.version)),
    )
    stop = threading.Event()
    thread = threading.Thread(target=agent.run, args=(stop,), daemon=True)
    r = Running(agent, stop, thread, taken)
    thread.start()
    running.append(r)
    return r


def wait_online(bus: PlanBus, uav: str, timeout: float = 3.0) -> None:
    assert wait_for(lambda: any(u.uav_id == uav for u in bus.uavs(NET)), timeout), (
        f"{uav} not online within {timeout} s"
    )


def plan_v(version: int) -> StoredPlan:
    return stored(spec_plan("vec-a"), version, network_id=NET)


def test_posted_plan_reaches_subscribed_agent(
    bus: PlanBus, endpoint: str, agents: list[Running]
) -> None:
    r = start_agent(agents, endpoint)
    wait_online(bus, "relay-1")
    time.sleep(0.1)  # let the start-up query (which finds nothing) finish
    plan = plan_v(1)
    bus.publish(plan)
    assert wait_for(lambda: r.version() == 1, timeout=10.0)
    assert r.agent.pushed >= 1  # it came by the push, not by a re-query
    assert r.agent.sim.plan == plan  # the same StoredPlan, field for field
    assert r.agent.sim.phase == "loop"


def test_late_joiner_gets_the_latest_plan_by_query(
    bus: PlanBus, endpoint: str, agents: list[Running]
) -> None:
    bus.publish(plan_v(1))
    bus.publish(plan_v(2))
    # the puts happen on the bus's thread: wait for them, or a slow one reaches the new agent
    assert wait_for(lambda: (bus.status().plans_published or 0) >= 2, timeout=10.0)
    r = start_agent(agents, endpoint)
    # (the taken list, not the held version: the hook runs just after the plan is applied)
    assert wait_for(lambda: [v for _, v in r.taken] == [2], timeout=10.0), r.taken
    assert r.agent.pushed == 0  # published before the agent started: it came by its query


def test_versions_apply_in_order_older_and_repeated_ignored(
    bus: PlanBus, endpoint: str, agents: list[Running]
) -> None:
    r = start_agent(agents, endpoint)
    wait_online(bus, "relay-1")
    time.sleep(0.1)
    v1, v3, v2 = plan_v(1), plan_v(3), plan_v(2)
    for plan in (v1, v3, v2, v3, v1):
        bus.publish(plan)
    assert wait_for(lambda: bool(r.taken) and r.taken[-1][1] == 3, timeout=10.0), r.taken
    assert wait_for(lambda: r.agent.ignored + r.agent.repeated >= 3, timeout=10.0)
    # strictly newer versions only: v2 never (v3 came first); v1 first unless the start-up
    # query's answer (the station's latest, v3) overtook the push of v1
    taken = [v for _, v in r.taken]
    assert taken in ([1, 3], [3]), taken
    assert r.agent.sim.plan == v3
    bus.publish(plan_v(4))
    assert wait_for(lambda: [v for _, v in r.taken] == [*taken, 4], timeout=10.0), r.taken


def test_unsigned_payloads_are_ignored_and_the_agent_survives(
    bus: PlanBus, endpoint: str, agents: list[Running]
) -> None:
    r = start_agent(agents, endpoint)
    wait_online(bus, "relay-1")
    time.sleep(0.1)
    session = bus.session
    assert session is not None
    other = plan_v(1).model_copy(update={"network_id": "elsewhere"})
    for payload in (
        b"not json",
        b'{"version": 1}',
        b"\xff\xfe\x00",
        other.model_dump_json().encode(),
    ):
        session.put(plan_key(NET), payload)
    assert wait_for(lambda: r.agent.drops.counts == {"unsigned": 4}, timeout=10.0)
    assert r.thread.is_alive() and r.version() is None
    bus.publish(plan_v(1))
    assert wait_for(lambda: r.version() == 1, timeout=10.0)


def test_agent_restarted_mid_flight_resumes_the_latest_plan(
    bus: PlanBus, endpoint: str, agents: list[Running]
) -> None:
    bus.publish(plan_v(1))
    first = start_agent(agents, endpoint)
    assert wait_for(lambda: first.version() == 1, timeout=10.0)
    assert wait_for(lambda: first.agent.sim.sim_time_s > 20.0, timeout=10.0)  # mid-flight
    first.halt()
    agents.remove(first)
    assert wait_for(lambda: not bus.uavs(NET), timeout=10.0)
    bus.publish(plan_v(2))  # posted while the UAV was down
    again = start_agent(agents, endpoint)
    assert wait_for(lambda: again.version() == 2, timeout=10.0)
    assert again.agent.sim.phase == "loop"


def test_liveliness_and_telemetry_tracked_by_the_station(
    bus: PlanBus, endpoint: str, agents: list[Running]
) -> None:
    bus.publish(plan_v(1))
    erep = start_agent(agents, endpoint, "relay-1", "erep")
    hover = start_agent(agents, endpoint, "relay-2", "hover")

    def both_report() -> bool:
        uavs = bus.uavs(NET)
        return len(uavs) == 2 and all(
            u.telemetry is not None and u.telemetry.plan_version == 1 for u in uavs
        )

    assert wait_for(both_report, timeout=10.0)
    uavs = bus.uavs(NET)
    assert [u.uav_id for u in uavs] == ["relay-1", "relay-2"]
    assert uavs[0].telemetry is not None and uavs[0].telemetry.mode == "erep"
    assert uavs[1].telemetry is not None and uavs[1].telemetry.phase == "hover"
    assert bus.uavs("another-network") == []
    hover.halt()
    agents.remove(hover)
    assert wait_for(lambda: [u.uav_id for u in bus.uavs(NET)] == ["relay-1"], timeout=10.0)
    assert erep.thread.is_alive()
    status = bus.status()
    assert status.ok is True and status.live_uavs == 1 and status.plans_published == 1
    assert status.mode == "router" and status.listen == [endpoint]


def test_queryable_answers_from_the_store_after_a_restart(endpoint: str) -> None:
    """A station restarted with an empty cache answers late joiners from its store."""
    in_store = plan_v(5)
    station = station_bus(
        zenoh_config("router", [endpoint], []),
        latest=lambda network_id: in_store if network_id == NET else None,
    )
    with station, zenoh.open(agent_zenoh_config([endpoint])) as client:
        replies = list(client.get(plan_key(NET), timeout=1.0))
        none = list(client.get(plan_key("unknown"), timeout=1.0))
    assert len(replies) == 1 and replies[0].ok is not None
    assert StoredPlan.model_validate_json(replies[0].ok.payload.to_bytes()) == in_store
    assert none == []


def test_publish_never_raises_without_a_session() -> None:
    idle = PlanBus(zenoh_config("peer", [], []))
    plan = plan_v(1)
    idle.publish(plan)  # logged, not raised
    assert idle.latest_plan(NET) == plan  # kept for the queryable once the session opens
    assert idle.status() == BusStatus(ok=False, mode="peer", session="closed")


def test_agent_reconnects_to_a_restarted_station(endpoint: str, agents: list[Running]) -> None:
    """The station's router goes away and comes back on the same endpoint: the agent's client
    session reconnects, its token reappears, and it takes the plan (push or resync query)."""
    first = station_bus(zenoh_config("router", [endpoint], []))
    first.start()
    r = start_agent(agents, endpoint, resync_s=1.0)
    wait_online(first, "relay-1")
    first.close()
    second = station_bus(zenoh_config("router", [endpoint], []))
    with second:
        second.publish(plan_v(7))
        assert wait_for(lambda: r.version() == 7, timeout=3.0)
        wait_online(second, "relay-1")
        assert wait_for(
            lambda: all(u.telemetry is not None for u in second.uavs(NET)), timeout=10.0
        )
    assert r.thread.is_alive()


def test_queryable_survives_a_failing_store_and_answers_wildcards(endpoint: str) -> None:
    def broken_store(_network_id: str) -> StoredPlan | None:
        raise StoreUnavailableError("disk I/O error")

    station = station_bus(zenoh_config("router", [endpoint], []), latest=broken_store)
    with station, zenoh.open(agent_zenoh_config([endpoint])) as client:
        pushed = plan_v(2)
        station.publish(pushed)
        station.publish(stored(spec_plan("vec-b"), 1, network_id="other"))
        mine = [r.ok for r in client.get(plan_key(NET), timeout=1.0)]
        every = [r.ok for r in client.get("erep/*/plan", timeout=1.0)]
    assert len(mine) == 1 and mine[0] is not None
    assert StoredPlan.model_validate_json(mine[0].payload.to_bytes()).version == 2
    # the cache answers with the very bytes that were pushed (and signed), not a re-serialisation
    assert mine[0].payload.to_bytes() == pushed.model_dump_json().encode()
    keys = sorted(str(s.key_expr) for s in every if s is not None)
    assert keys == ["erep/net/plan", "erep/other/plan"]


def test_a_depleted_uav_lands_and_leaves_the_network(
    bus: PlanBus, endpoint: str, agents: list[Running], caplog: pytest.LogCaptureFixture
) -> None:
    """Before: a depleted agent kept its liveliness token and stayed listed, and said nothing."""
    bus.publish(plan_v(1))
    with caplog.at_level(logging.INFO, logger="clients.agent"):
        r = start_agent(agents, endpoint, battery_wh=0.2)  # ~5 s of simulated flight
        assert wait_for(lambda: r.agent.sim.phase == "depleted", timeout=20.0)
        assert wait_for(lambda: not bus.uavs(NET), timeout=10.0)
    assert r.thread.is_alive()  # landed, not crashed
    assert "battery depleted" in caplog.text


def test_a_uav_enrolled_while_it_flies_is_listed(
    bus: PlanBus, endpoint: str, agents: list[Running]
) -> None:
    """Before: a UAV whose liveliness token reached the station before its key was enrolled was
    refused once (unenrolled) and then never listed, its token being declared only once: the
    e2e test of an agent started before its station failed whenever the agent connected first."""
    from clients.agent import AgentSettings
    from service.contract.signing import generate_private_key, public_key_b64
    from tests.agent.conftest import STATION_KEY, UAV_KEYS

    key = generate_private_key()
    settings = AgentSettings(
        network_id=NET,
        uav_id="enrolled-late",
        station_key=STATION_KEY.public_key(),
        key=key,
        speedup=100.0,
        telemetry_hz=50.0,
        query_timeout_s=0.5,
        connect=[endpoint],
    )
    agent = Agent(agent_zenoh_config([endpoint]), settings)
    stop = threading.Event()
    thread = threading.Thread(target=agent.run, args=(stop,), daemon=True)
    thread.start()
    agents.append(Running(agent, stop, thread))
    # its token and telemetry come and are refused: it is not enrolled
    assert wait_for(lambda: bus.rejected(NET).unenrolled >= 3, timeout=10.0)
    assert not bus.uavs(NET)
    UAV_KEYS.enrol(NET, "enrolled-late", public_key_b64(key))
    bus.recheck_token(NET, "enrolled-late")  # what PUT .../key does once the key is stored
    assert wait_for(lambda: [u.uav_id for u in bus.uavs(NET)] == ["enrolled-late"], timeout=10.0)
