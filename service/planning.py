"""Run the engine off the event loop: in worker processes (default) or in worker threads.

The planner is CPU-bound Python and numpy that holds the GIL most of the time, so threads keep the
event loop free but plan one at a time; worker processes plan on every core. ``plan_workers = 0``
(``EREP_PLAN_WORKERS``) selects threads.

Processes are anyio's worker pool (``anyio.to_process.run_sync``): the request and the plan cross
a pipe pickled, engine errors are raised again as their own class (they pickle with their field
errors), and at most ``workers`` processes exist, one plan each at a time (a ``CapacityLimiter``).
A plan that runs longer than ``timeout_s`` is cancelled and, since the call is ``cancellable``,
its worker is killed with SIGKILL: an expensive request cannot hold a core for minutes. A worker
that dies makes that request a 503; the next request starts a fresh worker.

Backpressure: at most ``max_queued`` requests wait for a free planner (``EREP_MAX_QUEUED_PLANS``);
one more is refused at once with ``PlannerBusyError`` (503, ``Retry-After``) instead of joining an
unbounded queue, so that the requests that are answered keep their latency. ``admit()`` takes a
place before the request's body is even read (``service.admission`` on ``POST /plan``);
``plan(request, admission)`` then plans in that place.
"""

from __future__ import annotations

import gc
import logging
import os
from pathlib import Path

import anyio
import anyio.to_process
import anyio.to_thread
from anyio import BrokenWorkerProcess

from erep_engine.errors import ErepError
from erep_engine.planner import plan
from erep_engine.schema import Plan, PlanRequest
from service.contract import PlannerStatus
from service.errors import (
    PlannerBusyError,
    PlannerInternalError,
    PlannerUnavailableError,
    PlanTimeoutError,
)
from service.heap import freeze_start_up_objects

__all__ = ["Admission", "Planner"]

log = logging.getLogger(__name__)


#: Niceness of the worker processes: the server's event loop (admitting, refusing, answering)
#: is served first when the cores are busy, and a plan only takes the CPU it leaves.
WORKER_NICENESS = 10


def _lower_priority() -> None:
    current = os.nice(0)
    if current < WORKER_NICENESS:
        os.nice(WORKER_NICENESS - current)


def _warm() -> int:
    """Run in a fresh worker so that its first plan does not pay the engine's import."""
    import erep_engine.planner  # noqa: F401

    _lower_priority()
    freeze_start_up_objects()
    return os.getpid()


def _plan_in_worker(request: PlanRequest) -> tuple[int, Plan]:
    """The plan, and the worker process that made it."""
    _lower_priority()
    if gc.get_freeze_count() == 0:  # a worker anyio started by itself, without ``_warm``
        freeze_start_up_objects()
    return os.getpid(), plan(request)


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


class Admission:
    """A place among the requests a ``Planner`` plans or lets wait; ``release()`` frees it
    (once: a second call does nothing)."""

    def __init__(self, planner: Planner) -> None:
        self._planner: Planner | None = planner

    def release(self) -> None:
        """Give the place back."""
        if self._planner is not None:
            self._planner._pending -= 1
            self._planner = None


class Planner:
    """``await planner.plan(request)``: one engine run, at most ``max_concurrent`` at a time.

    With ``workers > 0``, requests wait for one of ``workers`` processes; with ``workers == 0``
    they run in threads (a plan past ``timeout_s`` is then answered as timed out, but its thread
    runs on: threads cannot be killed).
    """

    def __init__(
        self,
        workers: int,
        max_concurrent: int,
        timeout_s: float = 30.0,
        *,
        max_queued: int | None = None,
    ) -> None:
        """``max_queued``: requests allowed to wait for a planner (None: no bound)."""
        self.workers = workers
        self.max_concurrent = max_concurrent
        self.timeout_s = timeout_s
        self.max_queued = max_queued
        self._pending = 0
        self._refused = 0
        self._limiter: anyio.CapacityLimiter | None = None
        self._processes: anyio.CapacityLimiter | None = None
        self._replaced = 0
        self._timeouts = 0
        self._pids: set[int] = set()

    async def start(self) -> None:
        """Create the limiters and, with workers, start every worker process."""
        self._limiter = anyio.CapacityLimiter(self.max_concurrent)
        if self.workers == 0:
            log.info("planner: worker threads (at most %d at once)", self.max_concurrent)
            return
        self._processes = anyio.CapacityLimiter(self.workers)
        pids: list[int] = []

        async def warm() -> None:
            pids.append(await anyio.to_process.run_sync(_warm, limiter=self._processes))

        try:
            with anyio.fail_after(60):
                async with anyio.create_task_group() as group:
                    for _ in range(self.workers):
                        group.start_soon(warm)
        except (BrokenWorkerProcess, TimeoutError) as exc:
            raise PlannerUnavailableError("the planning worker processes failed to start") from exc
        self._pids.update(pids)
        log.info("planner: %d worker processes %s", self.workers, sorted(pids))

    @property
    def capacity(self) -> int:
        """Plans that run at once (the rest wait)."""
        return min(self.max_concurrent, self.workers) if self.workers else self.max_concurrent

    @property
    def pending(self) -> int:
        """Requests admitted and not answered yet: planning, waiting, or still being read."""
        return self._pending

    def admit(self) -> Admission:
        """A place for one more request, or ``PlannerBusyError`` at once when ``max_queued``
        already wait beyond the planners' capacity. Never waits."""
        if self.max_queued is not None and self._pending >= self.capacity + self.max_queued:
            self._refused += 1
            raise PlannerBusyError(
                f"{self._pending - self.capacity} requests already wait for a planner, the most "
                f"allowed (EREP_MAX_QUEUED_PLANS={self.max_queued})"
            )
        self._pending += 1
        return Admission(self)

    async def plan(self, request: PlanRequest, admission: Admission | None = None) -> Plan:
        """Plan ``request`` in ``admission``'s place (without one, ``admit()`` first); raises
        the engine's errors as the engine does, ``PlannerBusyError`` when no place is free,
        ``PlanTimeoutError`` past ``timeout_s`` and ``PlannerUnavailableError`` when its
        worker dies."""
        if self._limiter is None:
            raise RuntimeError("Planner.start() was not awaited")
        own = self.admit() if admission is None else None
        try:
            return await self._plan(request)
        finally:
            if own is not None:
                own.release()

    async def _plan(self, request: PlanRequest) -> Plan:
        assert self._limiter is not None
        async with self._limiter:
            try:
                with anyio.fail_after(self.timeout_s):
                    if self._processes is None:
                        return await anyio.to_thread.run_sync(plan, request, abandon_on_cancel=True)
                    pid, result = await anyio.to_process.run_sync(
                        _plan_in_worker, request, cancellable=True, limiter=self._processes
                    )
                    self._pids.add(pid)
            except TimeoutError:
                self._timeouts += 1
                if self._processes is not None:
                    log.warning("plan past %.0f s: its worker was killed", self.timeout_s)
                    await self._replace()
                raise PlanTimeoutError(
                    f"planning took longer than {self.timeout_s:g} s (EREP_PLAN_TIMEOUT_S) and "
                    "was stopped"
                ) from None
            except BrokenWorkerProcess as exc:
                log.error("a planning worker process died: replacing it")
                await self._replace()
                raise PlannerUnavailableError(
                    "a planning worker process died; retry the request"
                ) from exc
            except ErepError:
                raise
            except Exception as exc:  # a bug of the engine, raised in the worker
                raise PlannerInternalError(f"the engine failed: {exc!r}") from exc
        if not isinstance(result, Plan):  # pragma: no cover - the worker runs ``plan``
            raise PlannerInternalError(f"the planning worker returned {type(result).__name__}")
        return result

    async def _replace(self) -> None:
        """Start a worker in place of a killed one (so that the next plan does not pay the
        start-up within its time budget); a failure is logged, the next plan starts one."""
        self._replaced += 1
        try:
            with anyio.fail_after(60):
                self._pids.add(await anyio.to_process.run_sync(_warm, limiter=self._processes))
        except (BrokenWorkerProcess, TimeoutError):
            log.error("a replacement planning worker failed to start; the next plan tries again")

    def worker_pids(self) -> list[int]:
        """Process ids of the live worker processes (none with threads)."""
        self._pids = {pid for pid in self._pids if _alive(pid)}
        return sorted(self._pids)

    def status(self) -> PlannerStatus:
        """What ``/readyz`` reports."""
        return PlannerStatus(
            mode="processes" if self.workers > 0 else "threads",
            workers=self.workers if self.workers > 0 else self.max_concurrent,
            timeout_s=self.timeout_s,
            timeouts=self._timeouts,
            workers_replaced=self._replaced,
            refused_busy=self._refused,
            pending=self._pending,
            max_queued=self.max_queued,
        )
