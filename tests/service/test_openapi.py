"""The committed openapi.json is the contract: current, deterministic, complete."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import httpx
import pytest
from openapi_spec_validator import validate

from erep_engine.errors import DemandExceedsFairShareError, InfeasibleError
from erep_engine.planner import plan
from erep_engine.schema import PlanRequest
from service.examples import VEC_A_STORED_PLAN
from service.openapi import main, render
from service.openapi_doc import example_problem_requests, example_request, example_stored_plan
from tests.service.contract import OPENAPI_FILE

STORED_ONLY = ("plan_id", "version", "created_at")

OPERATIONS = {
    ("post", "/plan"): "create_plan",
    ("get", "/plans/{plan_id}"): "get_plan",
    ("get", "/plans/{plan_id}/request"): "get_plan_request",
    ("get", "/plans/{plan_id}/uavs"): "get_plan_uavs",
    ("get", "/networks"): "list_networks",
    ("get", "/networks/{network_id}/plan"): "get_latest_plan",
    ("get", "/networks/{network_id}/plans"): "list_plan_versions",
    ("get", "/networks/{network_id}/uavs"): "list_network_uavs",
    ("put", "/networks/{network_id}/uavs/{uav_id}/key"): "enrol_uav",
    ("delete", "/networks/{network_id}/uavs/{uav_id}/key"): "revoke_uav",
    ("get", "/station/key"): "get_station_key",
    ("get", "/healthz"): "healthz",
    ("get", "/readyz"): "readyz",
    ("get", "/plans/{plan_id}/mission"): "get_mission",
    ("get", "/plans/{plan_id}/plot.svg"): "get_plan_plot_svg",
    ("get", "/plans/{plan_id}/plot.png"): "get_plan_plot_png",
    ("get", "/networks/{network_id}/events"): "network_events",
}

#: Routes answering files or streams, not a JSON model: each documents its media types instead.
FILE_ROUTES = {
    "/plans/{plan_id}/mission",
    "/plans/{plan_id}/plot.svg",
    "/plans/{plan_id}/plot.png",
    "/networks/{network_id}/events",
}


@pytest.fixture(scope="module")
def doc() -> dict[str, Any]:
    parsed: dict[str, Any] = json.loads(render())
    return parsed


def test_committed_file_is_current(capsys):
    assert main(["--check", str(OPENAPI_FILE)]) == 0
    assert capsys.readouterr().err == ""


def test_check_detects_a_stale_file(tmp_path: Path, capsys):
    stale = tmp_path / "openapi.json"
    data = json.loads(OPENAPI_FILE.read_text())
    data["info"]["version"] = "0.0.0-stale"
    stale.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    assert main(["--check", str(stale)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "stale" in err and "make openapi" in err
    assert main(["--check", str(tmp_path / "missing.json")]) == 1
    assert "cannot read" in capsys.readouterr().err


def test_render_is_deterministic_and_printed_as_is(capsys):
    assert main([]) == 0
    printed = capsys.readouterr().out
    assert printed == render()
    assert printed.endswith("}\n")


def test_document_is_valid_openapi_31(doc):
    assert doc["openapi"].startswith("3.1")
    validate(doc)


def test_operation_ids_are_stable(doc):
    found = {
        (method, path): op["operationId"]
        for path, item in doc["paths"].items()
        for method, op in item.items()
    }
    assert found == OPERATIONS


def test_every_route_has_a_response_model_and_an_example(doc):
    for path, item in doc["paths"].items():
        for method, op in item.items():
            ok = [s for s in op["responses"] if s.startswith("2") and s != "204"]
            assert ok or "204" in op["responses"], (method, path)
            if path in FILE_ROUTES:
                for status in ok:
                    content = op["responses"][status]["content"]
                    assert content and all("schema" in m for m in content.values()), path
                continue
            for status in ok:
                media = op["responses"][status]["content"]["application/json"]
                assert "$ref" in media["schema"], (method, path, status)
                has_example = "example" in media or "examples" in media
                ref = media["schema"]["$ref"].rsplit("/", 1)[-1]
                has_example = has_example or "examples" in doc["components"]["schemas"][ref]
                assert has_example, (method, path, status)


def test_errors_are_documented_as_problem_json(doc):
    for path, item in doc["paths"].items():
        for method, op in item.items():
            for status, response in op["responses"].items():
                if int(status) >= 400 and not (path == "/readyz" and status == "503"):
                    assert list(response["content"]) == ["application/problem+json"], (
                        method,
                        path,
                        status,
                    )
    assert "HTTPValidationError" not in doc["components"]["schemas"]
    post = doc["paths"]["/plan"]["post"]
    assert set(post["responses"]) == {"200", "201", "401", "408", "413", "415", "422", "503"}
    examples = post["responses"]["422"]["content"]["application/problem+json"]["examples"]
    assert {e["value"]["type"] for e in examples.values()} == {
        "urn:erep:problem:invalid-request",
        "urn:erep:problem:demand-exceeds-fair-share",
        "urn:erep:problem:infeasible",
    }
    assert post["security"] == [{"bearer": []}]


def _close(captured: Any, computed: Any, where: str = "plan") -> None:
    """Same structure and strings; numbers within 0.1 % (or 1e-6 absolute near zero)."""
    if isinstance(captured, dict):
        assert set(captured) == set(computed), where
        for key in captured:
            _close(captured[key], computed[key], f"{where}.{key}")
    elif isinstance(captured, list):
        assert len(captured) == len(computed), where
        for i, (a, b) in enumerate(zip(captured, computed, strict=True)):
            _close(a, b, f"{where}[{i}]")
    elif isinstance(captured, float | int) and not isinstance(captured, bool):
        assert computed == pytest.approx(captured, rel=1e-3, abs=1e-6), where
    else:
        assert captured == computed, where


def test_examples_are_what_the_engine_answers(doc):
    """The captured examples are still the engine's answers (else: regenerate service/examples)."""
    example = doc["paths"]["/plan"]["post"]["responses"]["201"]["content"]["application/json"]
    captured = example["example"]
    assert captured == example_stored_plan().model_dump(mode="json")
    computed = plan(PlanRequest.model_validate(example_request())).model_dump(mode="json")
    _close({k: v for k, v in captured.items() if k not in STORED_ONLY}, computed)
    refused = example_problem_requests()
    with pytest.raises(DemandExceedsFairShareError):
        plan(PlanRequest.model_validate(refused["demand-exceeds-fair-share"]))
    with pytest.raises(InfeasibleError):
        plan(PlanRequest.model_validate(refused["infeasible"]))


def test_the_contract_check_refuses_what_the_document_does_not_allow():
    """``conforms`` (used by the contract tests) fails on a body, status or header off contract."""
    from openapi_core.exceptions import OpenAPIError

    from tests.service.contract import conforms

    request = httpx.Request("POST", "http://station.test/plan")
    json_type = {"content-type": "application/json"}
    wrong = [
        httpx.Response(201, headers={**json_type, "location": "/x"}, content=b'{"version": 1}'),
        httpx.Response(201, headers=json_type, content=json.dumps(VEC_A_STORED_PLAN).encode()),
        httpx.Response(418, headers=json_type, content=b"{}"),
        httpx.Response(
            422, headers={"content-type": "application/problem+json"}, content=b'{"type": 1}'
        ),
    ]
    for response in wrong:
        response.request = request
        with pytest.raises(OpenAPIError):
            conforms(response)
    right = httpx.Response(
        201,
        headers={**json_type, "location": "/plans/x"},
        content=json.dumps(VEC_A_STORED_PLAN).encode(),
    )
    right.request = request
    conforms(right)
