"""The append-only results file of a sweep (JSON Lines).

Each finished point is one line ``{"id", "task", "params", "result", "timing"}`` written with a
single ``write`` on an ``O_APPEND`` descriptor and ``fsync``-ed before the sweep goes on, so a
crash or ``kill -9`` loses at most the points still running. A kill can tear only the last line;
:meth:`ResultStore.load` drops a final line that is not complete JSON and :meth:`ResultStore.open`
(resume) truncates it before appending. ``id`` is a hash of (task, params): a resumed sweep
skips every point whose id is already in the file.

``result`` holds only what the point computes (deterministic); wall times and the worker name go
to ``timing``, so the canonical, sorted view (:meth:`canonical`) of an interrupted-and-resumed
sweep is byte-identical to an uninterrupted one.
"""
from __future__ import annotations

import hashlib
import json
import os
from typing import Any, Dict, Iterable, List, Mapping, Optional

from ..errors import ScenarioError


def point_id(task: str, params: Mapping[str, Any]) -> str:
    """Stable 16-hex-digit id of a point (sorted-key JSON of task and params)."""
    text = json.dumps({"task": task, "params": params}, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class ResultStore:
    """One sweep's results file. Use :meth:`open` to append; :meth:`load` to read."""

    def __init__(self, path: str):
        self.path = os.fspath(path)
        self._fd: Optional[int] = None
        self.records: Dict[str, Dict[str, Any]] = {}

    # reading -------------------------------------------------------------------------------
    def load(self) -> Dict[str, Dict[str, Any]]:
        """Records by id (later duplicates win); a torn or invalid last line is ignored.

        Raises:
            ScenarioError: a line other than the last is not valid JSON (the file is not ours).
        """
        self.records = {}
        if not os.path.exists(self.path):
            return self.records
        with open(self.path, "rb") as f:
            data = f.read()
        lines = data.split(b"\n")
        complete, tail = lines[:-1], lines[-1]  # tail: bytes after the last newline (torn write)
        for n, line in enumerate(complete, 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                rid = rec["id"]
            except (ValueError, KeyError, TypeError):
                if n == len(complete) and not tail:
                    break  # the last line itself is damaged: treat as torn
                raise ScenarioError("resume", f"{self.path} line {n} is not a sweep record; "
                                    "it is not a results file of this tool (choose another --out)") from None
            self.records[rid] = rec
        return self.records

    def valid_length(self) -> int:
        """Byte length of the file up to the end of its last complete, valid line."""
        if not os.path.exists(self.path):
            return 0
        with open(self.path, "rb") as f:
            data = f.read()
        end = data.rfind(b"\n") + 1
        if end:
            last_start = data.rfind(b"\n", 0, end - 1) + 1
            try:
                json.loads(data[last_start:end])
            except ValueError:
                end = last_start
        return end

    # writing -------------------------------------------------------------------------------
    def open(self, resume: bool) -> Dict[str, Dict[str, Any]]:
        """Open for appending; returns the finished records (empty when not resuming).

        Raises:
            ScenarioError: the file exists with records and ``resume`` is False (nothing already
                computed is overwritten silently).
        """
        folder = os.path.dirname(os.path.abspath(self.path))
        os.makedirs(folder, exist_ok=True)
        if resume:
            self.load()
            length = self.valid_length()
            if os.path.exists(self.path) and os.path.getsize(self.path) != length:
                os.truncate(self.path, length)  # drop a torn last line before appending
        else:
            if os.path.exists(self.path) and os.path.getsize(self.path) > 0:
                raise ScenarioError("resume", f"{self.path} already holds results; pass --resume to continue "
                                    "that sweep, or choose another --out")
            self.records = {}
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o666)
        return dict(self.records)

    def append(self, record: Mapping[str, Any]) -> None:
        """Write one record as one line and fsync it."""
        if self._fd is None:
            raise RuntimeError("ResultStore.append before open")
        line = json.dumps(record, sort_keys=True, separators=(",", ":"), allow_nan=False) + "\n"
        os.write(self._fd, line.encode())
        os.fsync(self._fd)
        self.records[record["id"]] = dict(record)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # views ---------------------------------------------------------------------------------
    def canonical(self, order: Optional[Iterable[str]] = None) -> List[Dict[str, Any]]:
        """Records without ``timing``, in ``order`` of ids (default: sorted by id)."""
        ids = list(order) if order is not None else sorted(self.records)
        return [{k: v for k, v in self.records[i].items() if k != "timing"} for i in ids if i in self.records]
