"""``--repair``: make a damaged results file resumable again (under the folder's lock)."""
from __future__ import annotations

import os

from .lock import folder_lock
from .store import RepairReport, ResultStore


def repair(results_path: str) -> RepairReport:
    """Keep the valid records of ``results_path`` (the first of each id), drop the rest into
    ``<file>.dropped`` (:meth:`ResultStore.repair`); returns what was kept and dropped."""
    with folder_lock(os.path.dirname(os.path.abspath(results_path))):
        return ResultStore(results_path).repair()
