"""``service.heap``: start-up objects leave the collector's passes, later garbage is still freed.

Run in a fresh interpreter so that the test process's own heap is left as it is.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import gc, weakref
    import erep_engine.planner  # what a planning worker holds before its first plan
    from service.heap import freeze_start_up_objects

    tracked = len(gc.get_objects())
    frozen = freeze_start_up_objects()
    assert frozen >= tracked // 2, (frozen, tracked)
    assert len(gc.get_objects()) < tracked // 10, len(gc.get_objects())

    class Node:
        pass

    a, b = Node(), Node()
    a.other, b.other = b, a  # a cycle made after start-up: only the collector frees it
    gone = weakref.ref(a)
    del a, b
    gc.collect()
    assert gone() is None, "a cycle made after the freeze was not collected"
    print(frozen)
    """
)


def test_start_up_objects_are_frozen_and_later_cycles_still_collected() -> None:
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert int(done.stdout) > 10_000  # numpy, scipy and pydantic alone are tens of thousands
