"""Engine speed: one plan on seeded random scenarios (N = 2, 5, 10, 20), by geometry and policy.

Scenarios are the study's (``erep_engine.study``, seed 2026): FAPs uniform in 50 x 50 x 20 m, 500
Mbit/s shared equally, minimum feasible power. Times are per ``plan()`` call on a validated
``PlanRequest`` (the request's validation is not timed), after one warm-up call; infeasible
scenarios are timed too (they cost the power search only) but the figures for feasible ones are
reported apart. Also: grid mode at 1 m on the two test vectors. Policies (exact geometry):
``default`` (manoeuvre model, auto loop, minimum power), ``article`` (the article's model and loop:
what the first engine planned), ``max_endurance`` (every power up to 20 dBm planned, the best
kept). Targets: article at N = 20 <= 5 ms median, default at N = 20 <= 20 ms, max_endurance at N =
20 <= 100 ms; grid on the test vectors <= 50 ms.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from erep_engine import InfeasibleError, plan
from erep_engine.schema import PlanRequest
from erep_engine.study import Scenario, StudyConfig, generate_scenarios
from tests.scenarios import VECTORS, vector_request

SCENARIOS_PER_N = 60
REPEATS = 3


def _stats(samples: list[float]) -> dict[str, float]:
    if not samples:
        return {"count": 0}
    ms = np.array(samples) * 1e3
    return {
        "count": len(samples),
        "median_ms": round(float(np.median(ms)), 3),
        "p95_ms": round(float(np.percentile(ms, 95)), 3),
        "max_ms": round(float(ms.max()), 3),
    }


def _time(body: Any) -> tuple[float, bool]:
    """Best of ``REPEATS`` runs of the engine on ``body``, validated once outside the timer."""
    request = PlanRequest.model_validate(body)
    best = float("inf")
    feasible = True
    for _ in range(REPEATS):
        started = time.perf_counter()
        try:
            plan(request)
        except InfeasibleError:
            feasible = False
        best = min(best, time.perf_counter() - started)
    return best, feasible


#: Options laid over each scenario's, by policy name.
POLICIES: dict[str, dict[str, Any]] = {
    "default": {},
    "article": {"energy_model": "article", "loop": "erep"},
    "max_endurance": {"tx_power": {"policy": "max_endurance"}},
}


def _with(request: PlanRequest, overrides: dict[str, Any]) -> dict[str, Any]:
    body = request.model_dump(mode="json", exclude_unset=True)
    body["options"] = {**body.get("options", {}), **overrides}
    return body


def _per_n(scenarios: list[Scenario], overrides: dict[str, Any]) -> dict[str, Any]:
    per_n: dict[str, Any] = {}
    for n in sorted({s.n_faps for s in scenarios}):
        every, feasible = [], []
        for scenario in (s for s in scenarios if s.n_faps == n):
            seconds, ok = _time(_with(scenario.request, overrides))
            every.append(seconds)
            if ok:
                feasible.append(seconds)
        per_n[str(n)] = {"all": _stats(every), "feasible": _stats(feasible)}
    return per_n


def run() -> dict[str, Any]:
    plan(vector_request(VECTORS[0]))  # warm the caches (V_me, rotor constants, imports)
    figures: dict[str, Any] = {"scenarios_per_n": SCENARIOS_PER_N, "timing": "best of 3 per plan"}
    for geometry in ("exact", "grid"):
        config = StudyConfig(
            scenarios_per_n=SCENARIOS_PER_N,
            fap_counts=(2, 5, 10, 20),
            seed=2026,
            geometry=geometry,
        )
        scenarios = generate_scenarios(config)
        figures[geometry] = _per_n(scenarios, {})
        if geometry == "exact":  # the default policy is the exact series itself
            figures["policies"] = {
                name: figures["exact"] if not overrides else _per_n(scenarios, overrides)
                for name, overrides in POLICIES.items()
            }
    vectors = {}
    for vector in VECTORS:
        runs = [_time(vector_request(vector))[0] for _ in range(5)]
        vectors[vector.name] = round(statistics.median(runs) * 1e3, 3)
    figures["grid_spec_vectors_median_ms"] = vectors
    figures["targets"] = {
        "article_n20_median_ms": 5.0,
        "default_n20_median_ms": 20.0,
        "max_endurance_n20_median_ms": 100.0,
        "grid_spec_vectors_ms": 50.0,
    }
    return figures


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
