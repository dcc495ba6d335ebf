"""Zenoh configuration: the station's settings, config files taken whole, the deploy examples."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import zenoh

from clients.agent import AgentSettings, agent_zenoh_config
from service.core.config import Settings
from service.errors import BusConfigError
from service.pubsub import PlanBus
from tests.agent.conftest import free_port

DEPLOY = Path(__file__).resolve().parents[2] / "deploy" / "zenoh"


@pytest.mark.parametrize("name", sorted(p.name for p in DEPLOY.glob("*.json5")))
def test_deploy_configs_are_valid_zenoh_configs(name: str) -> None:
    conf = zenoh.Config.from_file(str(DEPLOY / name))
    assert json.loads(conf.get_json("mode")) in ("router", "client", "peer")
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False


def test_settings_choose_mode_and_endpoints(monkeypatch: pytest.MonkeyPatch) -> None:
    port = free_port()
    monkeypatch.setenv("EREP_ZENOH_MODE", "router")
    monkeypatch.setenv("EREP_ZENOH_LISTEN", f"tcp/127.0.0.1:{port}")
    monkeypatch.setenv("EREP_ZENOH_CONNECT", "")
    with PlanBus.from_settings(Settings()) as bus:
        status = bus.status()
    assert status.ok is True
    assert (status.mode, status.listen, status.connect) == (
        "router",
        [f"tcp/127.0.0.1:{port}"],
        [],
    )


def test_a_config_file_is_taken_whole(tmp_path: Path) -> None:
    port = free_port()
    path = tmp_path / "station.json5"  # deploy/zenoh's own files: tests/agent/test_deploy.py
    path.write_text(
        f'{{ mode: "router", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},\n'
        "  scouting: { multicast: { enabled: false }, delay: 0 } }\n"
    )
    # the settings' own endpoints (another port) are not applied over the file
    settings = Settings(zenoh_config_file=path, zenoh_listen=[f"tcp/127.0.0.1:{free_port()}"])
    with PlanBus.from_settings(settings) as bus:
        assert bus.status().listen == [f"tcp/127.0.0.1:{port}"]
        # and it is a real router there: a client connects to the file's endpoint
        client_conf = agent_zenoh_config([f"tcp/127.0.0.1:{port}"])
        with zenoh.open(client_conf) as client:
            assert len(client.info.routers_zid()) == 1


def test_an_unreadable_config_file_fails_at_start_not_at_construction(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: 'router', listen: ")
    bus = PlanBus.from_settings(Settings(zenoh_config_file=bad))
    with pytest.raises(BusConfigError, match=r"bad\.json5"):
        bus.start()
    assert bus.status().ok is False


def test_agent_settings_refuse_nonsense() -> None:
    with pytest.raises(ValueError, match="speedup"):
        AgentSettings(network_id="n", uav_id="u", speedup=0)
    with pytest.raises(ValueError, match="telemetry_hz"):
        AgentSettings(network_id="n", uav_id="u", telemetry_hz=-1)
    with pytest.raises(ValueError, match="battery_wh"):
        AgentSettings(network_id="n", uav_id="u", battery_wh=0)
    with pytest.raises(ValueError, match="no station key"):
        AgentSettings(network_id="n", uav_id="u")


def test_erep_serve_names_an_unreadable_config_file(tmp_path: Path) -> None:
    """Before: the file's error was deferred and the station refused to start for another
    reason, naming Zenoh's default endpoint tcp/[::]:0 that nobody had configured."""
    import os
    import subprocess
    import sys

    bad = tmp_path / "bad.json5"
    bad.write_text("{ this is not json5")
    env = {**os.environ, "EREP_DATA_DIR": str(tmp_path / "d"), "EREP_ZENOH_CONFIG_FILE": str(bad)}
    env.pop("EREP_API_TOKEN", None)
    done = subprocess.run(
        [sys.executable, "-c", "from clients.cli import main; raise SystemExit(main())", "serve"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 1, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith(f"erep serve: zenoh config file {bad}"), last
    assert "EREP_ZENOH_CONFIG_FILE" in last and "[::]" not in last
