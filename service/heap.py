"""Keep the garbage collector's full passes short in the station and its planning workers.

A full (generation 2) collection walks every container object the process holds. After start-up
that is mostly the imported libraries (numpy, scipy, pydantic, FastAPI, zenoh...), which live as
long as the process: a full pass over them stalled the station's event loop for up to about
130 ms under load, and every request waiting on the loop (refusals included) waited with it.
``freeze_start_up_objects()`` moves what exists once start-up is done into the permanent
generation (``gc.freeze``), which collections skip; what requests allocate later is collected as
before. This is the use ``gc.freeze`` is documented for: objects that live as long as the process.
"""

from __future__ import annotations

import gc

__all__ = ["freeze_start_up_objects"]


def freeze_start_up_objects() -> int:
    """Collect once, then exclude every surviving object from later collections; returns how
    many objects were frozen."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()
