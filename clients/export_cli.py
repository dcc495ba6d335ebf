"""``erep export PLAN_JSON --format qgc|wpl|geojson [--loops N] -o FILE``: mission files.

Reads a plan (the JSON of ``erep plan`` or of ``GET /plans/{id}``) planned with
``options.origin`` and writes it as a QGroundControl plan, a ``QGC WPL 110`` mission (which
pymavlink, MAVProxy and Mission Planner load) or GeoJSON (``erep_engine.mission``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, get_args

from clients.exits import EPILOG, EXIT_BAD_INPUT, EXIT_ERROR, EXIT_OK, CliError
from clients.files import read_model
from erep_engine.mission import MissionFormat, mission_text
from erep_engine.schema import Plan

__all__ = ["read_plan", "register"]


def read_plan(source: str) -> Plan:
    """A ``Plan`` from a JSON file, or stdin for ``-``; ``CliError`` naming what is wrong."""
    return read_model(source, Plan, "a plan")


def _export(args: argparse.Namespace) -> int:
    plan = read_plan(args.plan)
    loops: int | None = args.loops
    if loops is not None and loops < 1:
        raise CliError(f"--loops {loops}: at least 1 is allowed", EXIT_BAD_INPUT)
    text = mission_text(plan, args.format, loops)
    if args.output == "-":
        sys.stdout.write(text)
        return EXIT_OK
    try:
        Path(args.output).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise CliError(f"cannot write {args.output}: {exc.strerror}", EXIT_ERROR) from exc
    return EXIT_OK


def register(subparsers: Any) -> None:
    """Add the ``export`` subcommand to the ``erep`` parser's subparsers."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "export",
        help="write a plan as a QGroundControl plan, a WPL mission or GeoJSON",
        description=(
            "Write a plan (JSON, planned with options.origin) as a mission file: qgc, a "
            "QGroundControl .plan; wpl, QGC WPL 110 text; geojson, FAPs, Pc, the loop and the "
            "feasible slice. A plan without options.origin is bad input (exit 2)."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("plan", metavar="PLAN_JSON", help="plan file, or - for stdin")
    parser.add_argument("--format", choices=get_args(MissionFormat), default="qgc")
    parser.add_argument(
        "--loops",
        type=int,
        metavar="N",
        help="times the loop is flown (default: the predicted endurance less a 20 %% reserve)",
    )
    parser.add_argument("-o", "--output", metavar="FILE", default="-", help="default: stdout")
    parser.set_defaults(func=_export)
