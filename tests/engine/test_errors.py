"""Bad input is refused with a message naming the value and what is allowed."""

from __future__ import annotations

import math
from typing import Any

import pytest

from erep_engine import (
    DemandExceedsFairShareError,
    ErepError,
    InfeasibleError,
    InvalidRequestError,
    plan,
)
from tests.scenarios import INFEASIBLE_DEMANDS, INFEASIBLE_FAPS, VEC_A, request


def test_spec_infeasible_example() -> None:
    req = request(INFEASIBLE_FAPS, INFEASIBLE_DEMANDS, tx_power={"policy": "fixed", "dbm": 20})
    with pytest.raises(DemandExceedsFairShareError, match=r"fap-3.*exceeds the fair share 260"):
        plan(req)
    req["options"]["demand_policy"] = "cap"
    with pytest.raises(InfeasibleError) as info:
        plan(req)
    message = str(info.value)
    assert "20 dBm" in message
    assert "'fap-2' and 'fap-3'" in message or "'fap-1' and 'fap-3'" in message
    assert "m more than their ranges" in message
    assert "needs at least" in message


def test_infeasible_at_max_power_of_the_search() -> None:
    req = request(((0, 0, 5), (200, 0, 5)), (100, 100))
    with pytest.raises(InfeasibleError, match=r"maximum transmit power 20 dBm.*200\.0 m apart"):
        plan(req)


def _base() -> dict[str, Any]:
    return request(VEC_A.faps, VEC_A.demands)


@pytest.mark.parametrize(
    ("mutate", "needle"),
    [
        (lambda r: r.update(faps=[]), "faps"),
        (lambda r: r["faps"][1].update(id="fap-1"), "appears twice"),
        (lambda r: r["faps"][0].update(demand_mbps=-1), "greater than or equal to 0"),
        (lambda r: r["faps"][0]["position"].update(z=-3), "below the ground"),
        (lambda r: r["faps"][0]["position"].update(x=math.nan), "finite"),
        (lambda r: r["faps"][0]["position"].update(y=math.inf), "finite"),
        (lambda r: r["faps"][0]["position"].update(x=1e153), "less than or equal to 100000"),
        (lambda r: r["faps"][0].update(demand_mbps=math.inf), "finite"),
        (lambda r: r["options"].update(colour="red"), "Extra inputs"),
        (lambda r: r["options"].update(geometry="voxels"), "'exact' or 'grid'"),
        (lambda r: r["options"].update(tx_power={"policy": "fixed", "dbm": math.nan}), "finite"),
        (
            lambda r: r["options"].update(tx_power={"policy": "min_feasible", "start_dbm": 30}),
            "start_dbm",
        ),
        (lambda r: r["options"].update(tx_power={"policy": "loud"}), "policy"),
        (lambda r: r["options"].update(min_separation_m=-1), "min_separation_m"),
        (lambda r: r["options"].update(grid_step_m=0), "grid_step_m"),
        (lambda r: r["options"].update(uav={"weight_n": 0}), "weight_n"),
        (lambda r: r["options"].update(battery_wh=-5), "battery_wh"),
        (lambda r: r.update(network_id="a/b"), "network_id"),
        (lambda r: r["options"].update(energy_model="zeng"), "energy_model"),
        (lambda r: r["options"].update(loop="figure-eight"), "loop"),
        (lambda r: r["options"].update(uav={"rotor": "tilt"}), "rotor"),
        (lambda r: r["options"].update(uav={"max_accel_mps2": 0}), "max_accel_mps2"),
        (lambda r: r["options"].update(uav={"max_accel_mps2": 20.5}), "max_accel_mps2"),
        (lambda r: r["options"].update(uav={"max_accel_mps2": math.nan}), "max_accel_mps2"),
        (lambda r: r["options"].update(wind={"speed_mps": -1, "from_deg": 0}), "speed_mps"),
        (lambda r: r["options"].update(wind={"speed_mps": math.nan, "from_deg": 0}), "speed_mps"),
        (lambda r: r["options"].update(wind={"speed_mps": 3, "from_deg": 360}), "from_deg"),
        (lambda r: r["options"].update(wind={"speed_mps": 3, "from_deg": -1}), "from_deg"),
        (lambda r: r["options"].update(wind={"speed_mps": 3, "from_deg": math.nan}), "from_deg"),
        (lambda r: r["options"].update(wind={"speed_mps": 20, "from_deg": 0}), "wind.speed_mps"),
        (
            lambda r: r["options"].update(
                uav={"max_speed_mps": 8}, wind={"speed_mps": 9, "from_deg": 0}
            ),
            "uav.max_speed_mps",
        ),
        (
            lambda r: r["options"].update(
                tx_power={"policy": "max_endurance", "max_dbm": math.inf}
            ),
            "max_dbm",
        ),
        # before: max_endurance had none of min_feasible's bounds, and a ladder of 1e-9 dB
        # steps over +-1e300 dBm validated and then planned for ever
        (
            lambda r: r["options"].update(tx_power={"policy": "max_endurance", "step_db": 1e-9}),
            "step_db",
        ),
        (
            lambda r: r["options"].update(tx_power={"policy": "max_endurance", "max_dbm": 1e300}),
            "max_dbm",
        ),
        (lambda r: r["faps"][0].update(id=""), "id"),
        (lambda r: r.update(extra=1), "Extra inputs"),
    ],
)
def test_invalid_requests(mutate: Any, needle: str) -> None:
    req = _base()
    mutate(req)
    with pytest.raises(InvalidRequestError, match=needle) as info:
        plan(req)
    assert isinstance(info.value, ValueError)
    assert info.value.errors, "field errors are listed"
    assert all({"loc", "msg", "type"} <= set(err) for err in info.value.errors)


def test_error_hierarchy() -> None:
    assert issubclass(DemandExceedsFairShareError, InvalidRequestError)
    assert issubclass(InvalidRequestError, ValueError)
    assert issubclass(InfeasibleError, ErepError)
    assert not issubclass(InfeasibleError, ValueError)
    codes = {
        c.code
        for c in (ErepError, InvalidRequestError, DemandExceedsFairShareError, InfeasibleError)
    }
    assert len(codes) == 4


def test_grid_too_fine_is_refused() -> None:
    req = request(
        VEC_A.faps,
        VEC_A.demands,
        geometry="grid",
        grid_step_m=0.05,
        tx_power={"policy": "fixed", "dbm": 20},
    )
    with pytest.raises(InvalidRequestError, match="point-FAP tests allowed"):
        plan(req)


def test_infeasible_by_separation_says_so() -> None:
    """Four FAPs a metre apart whose ranges (at most 231 m, at 20 dBm) are all shorter than a
    240 m separation: no point of the volume keeps it from every FAP, at any power."""
    req = request(
        ((0, 0, 5), (1, 0, 5), (0, 1, 5), (1, 1, 5)), (10, 10, 10, 10), min_separation_m=240
    )
    with pytest.raises(
        InfeasibleError,
        match=r"no relay position at each of 0 to 20 dBm.*"
        r"within min_separation_m 240 m of a FAP, and no point of the feasible volume "
        r"keeps min_separation_m from every FAP",
    ):
        plan(req)
    req["options"]["min_separation_m"] = 2  # above or below the square, clear of all four
    assert plan(req).tx_power_dbm == 0


def test_one_fap_is_not_plural() -> None:
    """Before: "... of 1 FAPs on a 780 Mbit/s channel"."""
    from erep_engine import DemandExceedsFairShareError, plan

    request = {
        "network_id": "one",
        "faps": [{"id": "a", "position": {"x": 0, "y": 0, "z": 10}, "demand_mbps": 900}],
    }
    with pytest.raises(DemandExceedsFairShareError) as refused:
        plan(request)
    assert "of 1 FAP on a 780 Mbit/s channel" in str(refused.value)
