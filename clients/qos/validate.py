"""``erep validate``: does the relay flying its loop still carry the FAPs' traffic?

Simulates a plan's network with ns-3 twice per seed, on the same seeds: the relay flying the plan's
loop (its waypoints, speeds and stops), and the relay hovering at Pc (the GWP point). Reports
throughput, mean and 90th-percentile delay and loss per FAP and in total, the loop's degradations
relative to hovering (the article's Table 5), their spread over the seeds, and a go / no-go: exit
4 when a FAP's mean throughput degradation exceeds ``--max-throughput-loss-pct``.

ns-3 runs in a subprocess (``python -m clients.qos.ns3_worker``) with a timeout: its C++ aborts
cannot be caught in Python. A missing or broken ns-3 is one line on stderr and exit 1.

The input is a plan with the FAP positions it was planned for, in any of three forms: a
``PlanRequest`` (planned here first), a ``{"request": ..., "plan": ...}`` document, or a ``Plan``
(or stored plan) with ``--request FILE``; or a stored plan fetched from a station with
``--server URL --plan-id ID`` (``GET /plans/{id}`` and ``GET /plans/{id}/request``).

The command line module (``clients/cli.py``) adds the subcommand with :func:`register`.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import signal
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from importlib.util import find_spec
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from pydantic import ValidationError

from clients.exits import (
    EXIT_BAD_INPUT,
    EXIT_ERROR,
    EXIT_INFEASIBLE,
    EXIT_OK,
    CliError,
    one_line,
)
from clients.files import read_json
from erep_engine.errors import ErepError, InfeasibleError, InvalidRequestError
from erep_engine.schema import Plan, PlanRequest, Position

from .errors import Ns3UnavailableError, QosError, QosInputError, SimulationError
from .report import (
    DEFAULT_MAX_THROUGHPUT_LOSS_PCT,
    ValidationReport,
    WorkerOutput,
    build_report,
    render_table,
)
from .scenario import Scenario, scenario_from_plan

if TYPE_CHECKING:  # httpx is imported when a stored plan is fetched (--server): erep[client]
    import httpx

__all__ = [
    "DEFAULT_RUNS",
    "EXIT_DEGRADED",
    "PlanInput",
    "estimate_timeout_s",
    "fetch_stored_plan",
    "ns3_installed",
    "read_plan_input",
    "register",
    "run_worker",
    "validate_plan",
]

log = logging.getLogger("erep.qos")

#: The loop degrades some FAP's throughput beyond the threshold: no-go.
EXIT_DEGRADED: Final = 4

#: Seeds per mode unless ``--runs`` says otherwise.
DEFAULT_RUNS: Final = 3
#: Simulated time of a plan that hovers (no loop to fly once) [s].
HOVER_PLAN_SECONDS: Final = 10.0
#: Exit code of the worker when ns-3 cannot be imported (``ns3_worker.EXIT_NS3_UNAVAILABLE``).
_WORKER_NS3_UNAVAILABLE: Final = 3
_HTTP_TIMEOUT_S: Final = 30.0

INSTALL_HINT: Final = "install the extra: pip install 'erep[qos]' (ns3==3.44.post0)"


class PlanInput:
    """A plan and the positions of its FAPs (from the request it was planned from)."""

    def __init__(self, plan: Plan, request: PlanRequest) -> None:
        self.plan = plan
        self.request = request

    @property
    def positions(self) -> dict[str, Position]:
        return request_positions(self.request)


def request_positions(request: PlanRequest) -> dict[str, Position]:
    """Each FAP's position in the local frame (geographic ones converted by the engine)."""
    return {
        fap.id: Position(x=float(x), y=float(y), z=float(z))
        for fap, (x, y, z) in zip(request.faps, request.fap_positions(), strict=True)
    }


def ns3_installed() -> bool:
    """Whether the PyPI ``ns3`` package is installed (not whether it loads: the worker says)."""
    return find_spec("ns3") is not None and find_spec("cppyy") is not None


def estimate_timeout_s(scenario: Scenario) -> float:
    """A generous wall-clock budget for the worker [s].

    Measured cost: 1-4 s of wall time per simulated second, growing with the number of receiving
    PHYs, with runs varying 2x; plus about 15 s to load ns-3. The budget allows 8 s per simulated
    second per run (scaled up beyond 5 FAPs) plus 120 s.
    """
    runs = len(scenario.seeds) * len(scenario.modes)
    per_second = 8.0 * max(1.0, (len(scenario.faps) + 1) / 6)
    return 120.0 + runs * scenario.seconds * per_second


def _last_lines(stderr: str, n: int = 1) -> str:
    lines = [
        line.strip()
        for line in stderr.splitlines()
        if line.strip() and "Failed to materialize symbols" not in line
    ]
    return " | ".join(lines[-n:]) if lines else "no message"


def run_worker(
    scenario: Scenario, *, timeout_s: float | None = None, python: str | None = None
) -> WorkerOutput:
    """Run the ns-3 worker on ``scenario`` in a subprocess and parse its JSON answer.

    Raises :class:`Ns3UnavailableError` if ns-3 is missing or does not load, and
    :class:`SimulationError` if the worker crashes, times out or answers unreadable JSON.
    """
    if python is None and not ns3_installed():
        raise Ns3UnavailableError(f"ns-3 is not installed; {INSTALL_HINT}")
    budget = estimate_timeout_s(scenario) if timeout_s is None else timeout_s
    package_root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (package_root, env.get("PYTHONPATH")) if p)
    command = [python or sys.executable, "-m", "clients.qos.ns3_worker"]
    log.info("running the ns-3 worker (budget %.0f s): %s", budget, " ".join(command))
    # The ns loader globs its working directory for libraries: give it an empty one.
    with tempfile.TemporaryDirectory(prefix="erep-ns3-") as workdir:
        try:
            done = subprocess.run(
                command,
                input=scenario.model_dump_json(),
                capture_output=True,
                text=True,
                timeout=budget,
                cwd=workdir,
                env=env,
                check=False,
            )
        except subprocess.TimeoutExpired as exc:
            raise SimulationError(
                f"ns-3 did not finish within {budget:.0f} s (killed); "
                "give fewer --seconds or --runs, or a larger --timeout"
            ) from exc
        except OSError as exc:
            raise Ns3UnavailableError(f"cannot start {command[0]}: {exc.strerror}") from exc
    if done.returncode == _WORKER_NS3_UNAVAILABLE:
        raise Ns3UnavailableError(f"{_last_lines(done.stderr)}; {INSTALL_HINT}")
    if done.returncode != 0:
        how = f"exit code {done.returncode}"
        if done.returncode < 0:
            how = f"signal {signal.Signals(-done.returncode).name}"
        raise SimulationError(f"the ns-3 worker failed ({how}): {_last_lines(done.stderr, 2)}")
    try:
        return WorkerOutput.model_validate_json(done.stdout)
    except ValidationError as exc:
        raise SimulationError(
            f"the ns-3 worker answered unreadable results: {exc.error_count()} error(s), "
            f"first: {exc.errors(include_url=False)[0]['msg']}"
        ) from exc


def default_seconds(plan: Plan) -> float:
    """One whole loop (rounded up to 0.1 s), or :data:`HOVER_PLAN_SECONDS` for a hover plan."""
    if plan.trajectory.kind == "hover" or plan.trajectory.loop_duration_s <= 0:
        return HOVER_PLAN_SECONDS
    return math.ceil(plan.trajectory.loop_duration_s * 10) / 10


def _plan_positions(plan: Plan, request: PlanRequest | None) -> dict[str, Position]:
    if request is not None:
        return request_positions(request)
    found: dict[str, Position] = {}
    for link in plan.faps:  # plans that carry their FAPs' positions
        position = getattr(link, "position", None)
        if isinstance(position, Position):
            found[link.id] = position
    return found


def validate_plan(
    plan: Plan,
    *,
    request: PlanRequest | None = None,
    positions: Mapping[str, Position] | None = None,
    seconds: float | None = None,
    runs: int = DEFAULT_RUNS,
    seed: int = 1,
    max_throughput_loss_pct: float = DEFAULT_MAX_THROUGHPUT_LOSS_PCT,
    timeout_s: float | None = None,
    python: str | None = None,
) -> tuple[ValidationReport, WorkerOutput]:
    """Simulate ``plan`` (loop and hover, seeds ``seed .. seed + runs - 1``) and report.

    The FAP positions come from ``positions``, else from ``request`` (the plan's request, which
    also gives the radio frequency and noise floor), else from the plan itself if it carries
    them. ``seconds`` defaults to one whole loop. Returns the report and the worker's raw runs.
    """
    if runs < 1:
        raise QosInputError(f"runs {runs} must be at least 1")
    if seed < 1:
        raise QosInputError(f"seed {seed} must be at least 1 (ns-3 RngRun)")
    duration = default_seconds(plan) if seconds is None else seconds
    if not (duration > 0 and math.isfinite(duration)):
        raise QosInputError(f"seconds {duration} must be a positive number")
    where = dict(positions) if positions is not None else _plan_positions(plan, request)
    radio = request.options.radio if request is not None else None
    scenario = scenario_from_plan(
        plan,
        where,
        seconds=duration,
        seeds=range(seed, seed + runs),
        frequency_hz=radio.frequency_hz if radio else 5.18e9,
        noise_dbm=radio.noise_dbm if radio else -85.0,
    )
    output = run_worker(scenario, timeout_s=timeout_s, python=python)
    report = build_report(
        output,
        network_id=plan.network_id,
        trajectory_kind=plan.trajectory.kind,
        demands=[(link.id, link.demand_mbps) for link in plan.faps],
        max_throughput_loss_pct=max_throughput_loss_pct,
    )
    return report, output


def _read_json(source: str) -> Any:
    """``clients.files.read_json``, its failures as this command's errors (same exit codes)."""
    try:
        return read_json(source)
    except CliError as exc:
        kind = QosInputError if exc.exit_code == EXIT_BAD_INPUT else QosError
        raise kind(str(exc)) from exc


def _model_error(source: str, what: str, exc: ValidationError) -> QosInputError:
    first = exc.errors(include_url=False)[0]
    loc = ".".join(str(p) for p in first["loc"]) or what
    return QosInputError(f"{source}: not a valid {what}: {loc}: {first['msg']}")


def read_plan_input(source: str, request_file: str | None = None) -> PlanInput:
    """A plan and its FAP positions from a JSON file (``-``: stdin).

    Accepts a ``PlanRequest`` (planned here), a ``{"request": ..., "plan": ...}`` document, or a
    ``Plan`` (or stored plan) together with ``request_file``.
    """
    data = _read_json(source)
    if not isinstance(data, dict):
        raise QosInputError(f"{source}: expected a JSON object (a plan or a request)")
    try:
        if "plan" in data and "request" in data:
            return PlanInput(
                Plan.model_validate(data["plan"]), PlanRequest.model_validate(data["request"])
            )
        if "trajectory" in data:
            plan = Plan.model_validate(data)
            if request_file is None:
                raise QosInputError(
                    f"{source}: a plan does not carry its FAPs' positions; give the request it "
                    "was planned from with --request FILE"
                )
            request = PlanRequest.model_validate(_read_json(request_file))
            return PlanInput(plan, request)
        request = PlanRequest.model_validate(data)
    except ValidationError as exc:
        raise _model_error(source, "plan or plan request", exc) from exc
    from erep_engine.planner import plan as plan_locally

    log.info("%s is a plan request: planning it first", source)
    return PlanInput(plan_locally(request), request)


def fetch_stored_plan(
    server: str, plan_id: str, token: str | None = None, *, client: httpx.Client | None = None
) -> PlanInput:
    """A stored plan and its request from a station: ``GET {server}/plans/{plan_id}[/request]``."""
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    base = server.rstrip("/")
    own = client is None
    import httpx

    http = client or httpx.Client(timeout=_HTTP_TIMEOUT_S)
    try:
        bodies = []
        for path in (f"/plans/{plan_id}", f"/plans/{plan_id}/request"):
            try:
                response = http.get(base + path, headers=headers)
            except httpx.HTTPError as exc:
                raise QosError(f"cannot reach the station at {server}: {exc}") from exc
            if response.status_code != 200:
                detail = response.text[:200].replace("\n", " ")
                raise QosError(f"GET {base}{path} answered {response.status_code}: {detail}")
            bodies.append(response.json())
    finally:
        if own:
            http.close()
    try:
        return PlanInput(Plan.model_validate(bodies[0]), PlanRequest.model_validate(bodies[1]))
    except ValidationError as exc:
        raise _model_error(server, "stored plan", exc) from exc


def _write_outputs(out: Path, report: ValidationReport, raw: WorkerOutput, table: str) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "qos-report.json").write_text(report.model_dump_json(indent=2) + "\n")
        (out / "qos-runs.json").write_text(raw.model_dump_json() + "\n")
        (out / "qos-table.txt").write_text(table + "\n")
    except OSError as exc:
        raise QosError(f"cannot write to {out}: {exc.strerror}") from exc


def _command(args: argparse.Namespace) -> int:
    """The ``erep validate`` subcommand; returns the exit code."""
    try:
        if args.server or args.plan_id:
            if not (args.server and args.plan_id) or args.file:
                raise QosInputError("give either PLAN_JSON, or both --server URL and --plan-id ID")
            given = fetch_stored_plan(args.server, args.plan_id, args.token)
        elif args.file:
            given = read_plan_input(args.file, args.request)
        else:
            raise QosInputError("give PLAN_JSON ('-' for stdin), or --server URL --plan-id ID")
        report, raw = validate_plan(
            given.plan,
            request=given.request,
            seconds=args.seconds,
            runs=args.runs,
            seed=args.seed,
            max_throughput_loss_pct=args.max_throughput_loss_pct,
            timeout_s=args.timeout,
        )
    except InfeasibleError as exc:
        return _fail(f"infeasible: {exc}", EXIT_INFEASIBLE)
    except InvalidRequestError as exc:  # also QosInputError
        return _fail(f"bad input: {exc}", EXIT_BAD_INPUT)
    except ErepError as exc:  # QosError, Ns3UnavailableError, SimulationError
        return _fail(str(exc), EXIT_ERROR)
    table = render_table(report)
    if args.out:
        try:
            _write_outputs(Path(args.out), report, raw, table)
        except QosError as exc:
            return _fail(str(exc), EXIT_ERROR)
    print(report.model_dump_json(indent=2) if args.json else table)
    return EXIT_OK if report.ok else EXIT_DEGRADED


def _fail(message: str, code: int) -> int:
    print(f"erep validate: {one_line(message)}", file=sys.stderr)
    return code


EPILOG: Final = f"""exit codes:
  {EXIT_OK}  go: no FAP loses more than --max-throughput-loss-pct of its throughput on the loop
  {EXIT_ERROR}  other failure: ns-3 missing or broken, simulation crashed or timed out, station
     unreachable, file unreadable
  {EXIT_BAD_INPUT}  bad input: malformed JSON, not a plan or request, a bad option
  {EXIT_INFEASIBLE}  infeasible: the request given cannot be planned
  {EXIT_DEGRADED}  no-go: some FAP loses more than --max-throughput-loss-pct on the loop (named)
"""


def _positive_float(text: str) -> float:
    value = float(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text} is not a positive number")
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} is not a positive integer")
    return value


def register(subparsers: Any) -> None:
    """Add ``validate`` to the ``erep`` command's subparsers (``argparse`` sub-action)."""
    parser = subparsers.add_parser(
        "validate",
        help="packet-level check of a plan with ns-3: loop against hovering",
        description=(
            "Simulate the plan's network with ns-3 (802.11ac 160 MHz, Minstrel, CoDel, Poisson "
            "UDP from every FAP to the relay), the relay flying the plan's loop and hovering at "
            "Pc on the same seeds; report throughput, delay and loss and the loop's degradations."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "file",
        nargs="?",
        metavar="PLAN_JSON",
        help="a plan request, a {request, plan} document, or a plan with --request; - for stdin",
    )
    parser.add_argument("--request", metavar="FILE", help="the request PLAN_JSON was planned from")
    parser.add_argument(
        "--seconds",
        type=_positive_float,
        help="simulated seconds per run (default: one whole loop; 10 s for a hover plan)",
    )
    parser.add_argument(
        "--runs",
        type=_positive_int,
        default=DEFAULT_RUNS,
        help=f"seeds per mode (default {DEFAULT_RUNS})",
    )
    parser.add_argument(
        "--seed", type=_positive_int, default=1, help="first seed, ns-3 RngRun (default 1)"
    )
    parser.add_argument(
        "--max-throughput-loss-pct",
        type=float,
        default=DEFAULT_MAX_THROUGHPUT_LOSS_PCT,
        help="no-go above this mean throughput loss of any FAP [%%] (default %(default)g)",
    )
    parser.add_argument(
        "--timeout", type=_positive_float, help="wall-clock limit of ns-3 [s] (default: estimated)"
    )
    parser.add_argument(
        "--out", metavar="DIR", help="write qos-report.json, qos-runs.json, qos-table.txt"
    )
    parser.add_argument("--json", action="store_true", help="print the JSON report, not the table")
    parser.add_argument("--server", metavar="URL", help="fetch the stored plan from this station")
    parser.add_argument("--plan-id", metavar="ID", help="the stored plan's id (with --server)")
    parser.add_argument(
        "--token",
        default=os.environ.get("EREP_API_TOKEN"),
        help="bearer token for --server (default: $EREP_API_TOKEN)",
    )
    parser.set_defaults(func=_command)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m clients.qos.validate ...``: the subcommand on its own."""
    parser = argparse.ArgumentParser(prog="erep")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["validate", *(argv if argv is not None else sys.argv[1:])])
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    code: int = args.func(args)
    return code


if __name__ == "__main__":
    raise SystemExit(main())
