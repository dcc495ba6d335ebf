"""Issue 11's attacks on an agent, by a plain zenoh-python session on the same router.

Each attacker session has no credentials, only the key expressions. Before signed plans, every one
of these steered or crashed the agent; now the agent drops them, keeps flying the real plan and
takes the next real one.
"""

from __future__ import annotations

import json
import logging
import math
import random
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh

from clients.agent import agent_zenoh_config
from service.contract import ack_key, plan_key
from service.contract.signing import generate_private_key, now_ms, sign
from service.pubsub import PlanBus
from tests.agent.conftest import STATION_KEY, wait_for
from tests.agent.test_bus import NET, Running, agents, plan_v, start_agent, wait_online

__all__ = ["agents"]  # the fixture, shared with test_bus

FAR = 5_000.0  # [m]: the forged plans' waypoints, well beyond the 1000 m geofence


@pytest.fixture
def attacker(endpoint: str, bus: PlanBus) -> Iterator[zenoh.Session]:
    """A plain zenoh-python client session: no key, no certificate."""
    with zenoh.open(agent_zenoh_config([endpoint])) as session:
        yield session


@pytest.fixture
def flying(bus: PlanBus, endpoint: str, agents: list[Running]) -> Running:
    """An enrolled agent flying the real plan v1."""
    bus.publish(plan_v(1))
    r = start_agent(agents, endpoint)
    assert wait_for(lambda: r.version() == 1, timeout=10.0)
    wait_online(bus, "relay-1")
    return r


def forged_dump(version: int = 10**18, offset: float = FAR, **update: Any) -> dict[str, Any]:
    """The real plan's JSON with another version and every waypoint moved ``offset`` m east."""
    data: dict[str, Any] = json.loads(plan_v(1).model_dump_json())
    data["version"] = version
    for w in data["trajectory"]["waypoints"]:
        w["x"] += offset
    data.update(update)
    return data


def signed_put(
    session: zenoh.Session,
    payload: bytes,
    *,
    key: Any = STATION_KEY,
    version: int = 1,
    network_id: str = NET,
    key_expr: str | None = None,
    issued_ms: int | None = None,
) -> None:
    """Put ``payload`` on the network's plan key with a signature made by ``key``."""
    where = key_expr or plan_key(NET)
    attachment = sign(
        key, "plan", where, payload, network_id=network_id, version=version, issued_ms=issued_ms
    )
    session.put(plan_key(NET), payload, attachment=attachment)


def still_flies_v1_then_takes_v2(r: Running, bus: PlanBus, drops: int) -> None:
    assert wait_for(lambda: r.agent.drops.total() >= drops, timeout=10.0), r.agent.drops.counts
    assert r.thread.is_alive()
    assert r.version() == 1 and r.agent.sim.phase in ("loop", "transit")
    x, y, _ = r.agent.sim.position
    assert math.hypot(x, y) < 500.0  # still near the real loop
    bus.publish(plan_v(2))
    assert wait_for(lambda: r.version() == 2, timeout=10.0), r.agent.drops.counts


def test_a_forged_huge_version_far_away_plan_is_dropped_and_never_locks_out(
    flying: Running, bus: PlanBus, attacker: zenoh.Session
) -> None:
    """Before: taken at once (flew 5 km off), and every real plan after it was ignored."""
    payload = json.dumps(forged_dump()).encode()
    attacker.put(plan_key(NET), payload)  # unsigned
    signed_put(attacker, payload, key=generate_private_key(), version=10**18)  # another key
    still_flies_v1_then_takes_v2(flying, bus, drops=2)
    assert flying.agent.drops.counts == {"unsigned": 1, "forged": 1}


def test_an_altered_signed_plan_is_dropped(
    flying: Running, bus: PlanBus, attacker: zenoh.Session
) -> None:
    """A real signature with the payload, the version or the key expression changed."""
    real = plan_v(5).model_dump_json().encode()
    attachment = sign(STATION_KEY, "plan", plan_key(NET), real, network_id=NET, version=5)
    altered = real.replace(b'"version":5', b'"version":6')
    attacker.put(plan_key(NET), altered, attachment=attachment)
    moved = json.dumps(forged_dump(version=5)).encode()
    attacker.put(plan_key(NET), moved, attachment=attachment)
    # signed for another network's key, replayed on this one
    other = sign(STATION_KEY, "plan", plan_key("other"), real, network_id="other", version=5)
    attacker.put(plan_key(NET), real, attachment=other)
    # a real signature of another version
    v9 = sign(STATION_KEY, "plan", plan_key(NET), real, network_id=NET, version=9)
    attacker.put(plan_key(NET), real, attachment=v9)
    still_flies_v1_then_takes_v2(flying, bus, drops=4)
    assert flying.agent.drops.counts == {"forged": 4}


def test_replays_and_versions_not_newer_are_dropped(
    flying: Running, bus: PlanBus, attacker: zenoh.Session
) -> None:
    """A captured plan put again: an older version, another plan of the same version, or a
    plan whose signature was issued long ago (an agent restarted would take it otherwise)."""
    captured: list[tuple[bytes, bytes | None]] = []

    def capture(sample: zenoh.Sample) -> None:
        att = sample.attachment
        captured.append((sample.payload.to_bytes(), None if att is None else att.to_bytes()))

    with attacker.declare_subscriber(plan_key(NET), capture):
        time.sleep(0.2)
        bus.publish(plan_v(2))
        assert wait_for(lambda: flying.version() == 2 and len(captured) == 1, timeout=10.0)
    v0 = plan_v(1).model_copy(update={"version": 1}).model_dump_json().encode()
    signed_put(attacker, v0, version=1)  # older than the flown v2
    same = plan_v(2).model_dump_json().encode()  # v2, another plan id
    signed_put(attacker, same, version=2)
    v3 = plan_v(3).model_dump_json().encode()
    signed_put(attacker, v3, version=3, issued_ms=now_ms() - 3_600_000)  # signed an hour ago
    payload, attachment = captured[0]
    attacker.put(plan_key(NET), payload, attachment=attachment)  # the real push, replayed
    assert wait_for(lambda: flying.agent.drops.total() >= 3 and flying.agent.repeated >= 1, 10.0)
    assert flying.agent.drops.counts == {"replayed": 2, "not-newer": 1}
    assert flying.version() == 2
    bus.publish(plan_v(4))
    assert wait_for(lambda: flying.version() == 4, timeout=10.0)


def test_a_plan_of_another_network_is_dropped(
    flying: Running, bus: PlanBus, attacker: zenoh.Session
) -> None:
    other = json.dumps(forged_dump(version=7, offset=0.0, network_id="elsewhere")).encode()
    signed_put(attacker, other, version=7)  # signed for this key, names another network
    still_flies_v1_then_takes_v2(flying, bus, drops=1)
    assert flying.agent.drops.counts == {"other-network": 1}


def test_a_rogue_queryable_cannot_hand_a_forgery_to_a_starting_agent(
    bus: PlanBus, endpoint: str, agents: list[Running], attacker: zenoh.Session
) -> None:
    """Before: the agent's start-up query took the rogue answer."""
    forged = json.dumps(forged_dump(version=10**18)).encode()
    bad_key = generate_private_key()

    def answer(query: zenoh.Query) -> None:
        query.reply(plan_key(NET), forged)
        query.reply(
            plan_key(NET),
            forged,
            attachment=sign(bad_key, "plan", plan_key(NET), forged, network_id=NET, version=10**18),
        )
        query.drop()  # type: ignore[no-untyped-call]

    with attacker.declare_queryable(plan_key(NET), answer):
        bus.publish(plan_v(3))
        r = start_agent(agents, endpoint)
        assert wait_for(lambda: r.version() == 3, timeout=10.0)
        assert wait_for(lambda: r.agent.drops.total() >= 1, timeout=10.0)
    # every reply reaches the agent (no consolidation): both forgeries are dropped, each kind
    assert wait_for(lambda: {"unsigned", "forged"} <= set(r.agent.drops.counts), timeout=10.0)
    assert set(r.agent.drops.counts) <= {"unsigned", "forged"}
    bus.publish(plan_v(4))
    assert wait_for(lambda: r.version() == 4, timeout=10.0)


@pytest.mark.parametrize(
    ("change", "why"),
    [
        ({"speed_mps": 0.0}, "speed_mps"),  # before: ZeroDivisionError in the simulator
        ({"speed_mps": -3.0}, "speed_mps"),
        ({"speed_mps": float("nan")}, "not a finite number"),
        ({"waypoint_x": float("nan")}, "not a finite number"),
        ({"waypoint_x": FAR}, "geofence"),
        ({"battery_wh": float("inf")}, "not a finite number"),
        ({"hover_s": -1.0}, "hovers"),
    ],
)
def test_a_signed_but_unsafe_plan_is_refused_and_acknowledged_as_rejected(
    flying: Running, bus: PlanBus, attacker: zenoh.Session, change: dict[str, float], why: str
) -> None:
    """A station bug (or a stolen key) cannot crash the UAV nor fly it off: the plan is refused
    whole, the refusal is acknowledged, and the UAV flies on its plan."""
    data: dict[str, Any] = json.loads(plan_v(1).model_dump_json())
    data["version"] = 2
    data["plan_id"] = "00000000-0000-4000-8000-000000000002"
    if "waypoint_x" in change:
        data["trajectory"]["waypoints"][1]["x"] = change["waypoint_x"]
    elif "hover_s" in change:
        data["trajectory"]["waypoints"][1]["hover_s"] = change["hover_s"]
    else:
        data.update(change)
    payload = json.dumps(data).encode()  # NaN and Infinity as JSON's usual extension
    acks: list[dict[str, Any]] = []
    with attacker.declare_subscriber(
        ack_key(NET, "relay-1"), lambda s: acks.append(json.loads(s.payload.to_bytes()))
    ):
        time.sleep(0.2)
        signed_put(attacker, payload, version=2)
        assert wait_for(lambda: flying.agent.refused == 1 and bool(acks), timeout=10.0)
    assert flying.thread.is_alive() and flying.version() == 1
    assert acks[0]["status"] == "rejected" and why in acks[0]["reason"]
    assert acks[0]["version"] == 2
    bus.publish(plan_v(3))
    assert wait_for(lambda: flying.version() == 3, timeout=10.0)

    def refusal_listed() -> bool:
        uavs = bus.uavs(NET)
        return bool(uavs) and uavs[0].last_refusal is not None
        # the station took the signed rejection

    assert wait_for(refusal_listed, timeout=10.0)
    assert wait_for(lambda: bus.uavs(NET)[0].acknowledged_version == 3, timeout=10.0)


def _mutations(rng: random.Random, base: bytes, attachment: bytes) -> Iterator[tuple[bytes, Any]]:
    """Random bytes, and the real plan and signature with bytes flipped, cut or repeated."""
    for _ in range(60):
        yield rng.randbytes(rng.randint(0, 400)), None
    for _ in range(120):
        data = bytearray(base)
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        yield bytes(data), attachment if rng.random() < 0.7 else None
    for _ in range(60):
        att = bytearray(attachment)
        att[rng.randrange(len(att))] = rng.randrange(256)
        yield base, bytes(att)
    for _ in range(20):
        cut = rng.randrange(len(base))
        yield base[:cut], attachment
        yield base * 3, attachment
    number_keys = [b'"x":', b'"y":', b'"z":', b'"speed_mps":', b'"hover_s":', b'"battery_wh":']
    for _ in range(40):  # insane numbers, correctly signed (a station bug)
        text = base
        for key in rng.sample(number_keys, 2):
            value = rng.choice([b"NaN", b"-Infinity", b"1e308", b"-0.0", b"0", b"-1e9"])
            head, sep, tail = text.partition(key)
            if sep:
                rest = tail.split(b",", 1)
                text = head + sep + value + (b"," + rest[1] if len(rest) > 1 else b"}")
        yield text, sign(STATION_KEY, "plan", plan_key(NET), text, network_id=NET, version=2)


def test_fuzz_random_and_mutated_plans_never_crash_the_agent(
    flying: Running, bus: PlanBus, attacker: zenoh.Session
) -> None:
    rng = random.Random(11)
    real = plan_v(2).model_dump_json().encode()
    attachment = sign(STATION_KEY, "plan", plan_key(NET), real, network_id=NET, version=2)
    sent = 0
    for payload, att in _mutations(rng, real, attachment):
        if payload == real and att == attachment:
            continue
        attacker.put(plan_key(NET), payload, attachment=att)
        sent += 1
        if sent % 50 == 0:
            time.sleep(0.05)  # within the agent's inbox

    def handled() -> bool:
        a = flying.agent
        return a.drops.total() + a.refused + (1 if flying.version() != 1 else 0) >= sent - 5

    wait_for(handled, timeout=15.0)
    assert flying.thread.is_alive()
    held = flying.agent.sim.plan
    assert held is not None
    if held.version != 1:  # a mutation that kept the plan valid and safe: it must be sound
        assert flying.agent.plan_problem(held) is None
    bus.publish(plan_v(3))
    assert wait_for(lambda: flying.version() == 3, timeout=10.0), flying.agent.drops.counts
    assert flying.agent.sim.phase in ("loop", "transit")


def test_garbage_is_logged_once_and_short(
    flying: Running,
    bus: PlanBus,
    attacker: zenoh.Session,
    caplog: pytest.LogCaptureFixture,
    tmp_path: Path,
) -> None:
    """Before: each garbage payload was copied into the log about three times (10 x 1 MiB grew a
    log by 29 MiB)."""
    with caplog.at_level(logging.DEBUG):
        for i in range(10):  # blocking, so that Zenoh itself drops none of them under load
            attacker.put(
                plan_key(NET),
                bytes([65 + i]) * (1 << 20),
                congestion_control=zenoh.CongestionControl.BLOCK,
            )
        assert wait_for(lambda: flying.agent.drops.total() >= 10, timeout=10.0)
    logged = sum(len(r.getMessage()) for r in caplog.records)
    assert logged < 4096, logged
    assert flying.thread.is_alive()
