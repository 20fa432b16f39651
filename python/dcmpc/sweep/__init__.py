"""Sweeps: many independent points (max-push searches, ceilings, soak runs) on Dask or in-process.

- :mod:`.store`: the append-only results file (one JSON line per finished point, fsynced), read
  back tolerantly (a torn last line from a kill is dropped) so a resumed sweep skips finished points;
- :mod:`.tasks`: the registry of point functions a worker can run, by name;
- :mod:`.engine`: :func:`run_sweep` (a ``dask.distributed`` LocalCluster by default, a scheduler
  address for a real cluster, or ``workers=0`` in-process) with progress lines.
"""
from .engine import Point, SweepResult, run_sweep
from .store import ResultStore, point_id

__all__ = ["Point", "SweepResult", "run_sweep", "ResultStore", "point_id"]
