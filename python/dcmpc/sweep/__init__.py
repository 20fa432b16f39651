"""Sweeps: many independent points (max-push searches, ceilings, soak runs) on Dask or in-process.

- :mod:`.store`: the append-only results file (one JSON line per finished point, every write
  checked, fsynced), read back strictly (a torn last line from a kill is dropped; any other bad line
  is refused, and :mod:`.repair` keeps the valid records) so a resumed sweep skips finished points;
- :mod:`.lock`: one run per output folder (``flock``, released by the kernel on ``kill -9``);
- :mod:`.tasks`: the registry of point functions a worker can run, by name;
- :mod:`.engine`: :func:`run_sweep` (a ``dask.distributed`` LocalCluster by default, a scheduler
  address for a real cluster, or ``workers=0`` in-process) with progress lines.
"""
from .engine import Backend, Point, SweepResult, run_sweep
from .lock import folder_lock
from .repair import repair
from .store import ResultStore, point_id

__all__ = ["Backend", "Point", "SweepResult", "run_sweep", "ResultStore", "point_id", "folder_lock", "repair"]
