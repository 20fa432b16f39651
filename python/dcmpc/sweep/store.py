"""The append-only results file of a sweep (JSON Lines).

Each finished point is one line ``{"id", "task", "params", "result", "timing"}`` (``id`` = the hash
of task and params, :func:`point_id`), written to an ``O_APPEND`` descriptor and ``fsync``-ed before
the sweep goes on. Every write is checked: a short write is continued, a failing one (a full disk:
ENOSPC, a quota, an I/O error) truncates the file back to its last complete record and stops the
sweep with a one-line error, so a record is never torn in the middle of the file.

Reading (:meth:`ResultStore.load`, ``--resume``): a last line without its newline (a kill during
a write) is dropped and truncated before appending; any other line that is not a record (not JSON,
JSON but not a sweep record, or a record whose id does not match its task and params) makes the
file damaged: resume refuses it, naming the first bad line, and :meth:`ResultStore.repair`
(``--repair``) rewrites it with only the valid records (the first of each id), saving the dropped
lines verbatim in ``<file>.dropped``, so that it resumes.

``result`` holds only what the point computes (deterministic); wall times and the worker name go
to ``timing``, so the canonical, sorted view (:meth:`canonical`) of an interrupted-and-resumed
sweep is byte-identical to an uninterrupted one.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Tuple

from ..atomic import atomic_open
from ..errors import ScenarioError
from ..input_limits import shorten

#: the write wrapper every record goes through (fault-injection tests replace it: ENOSPC, short writes)
write = os.write


def point_id(task: str, params: Mapping[str, Any]) -> str:
    """Stable 16-hex-digit id of a point (sorted-key JSON of task and params)."""
    text = json.dumps({"task": task, "params": params}, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def check_record(line: bytes) -> Tuple[Optional[Dict[str, Any]], str]:
    """(record, "") for a valid record line, else (None, why it is not one)."""
    try:
        rec = json.loads(line)
    except (ValueError, UnicodeDecodeError):
        return None, "not JSON"
    if not isinstance(rec, dict):
        return None, f"JSON {type(rec).__name__}, not a sweep record"
    missing = [k for k in ("id", "task", "params", "result") if k not in rec]
    if missing:
        return None, f"JSON without {', '.join(repr(k) for k in missing)}, not a sweep record"
    if not (isinstance(rec["task"], str) and isinstance(rec["params"], dict) and isinstance(rec["result"], dict)):
        return None, "a record with a task, params or result of the wrong type"
    try:
        expected = point_id(rec["task"], rec["params"])
    except (TypeError, ValueError):
        return None, "a record whose params are not plain JSON"
    if rec["id"] != expected:
        return None, "a record whose id does not match its task and params"
    return rec, ""


@dataclass
class Scan:
    """What a results file holds: valid records (first of each id, in file order), damaged lines
    ``(line number, reason, bytes)``, later duplicates of an id, and a torn tail (bytes after the last newline)."""

    records: Dict[str, Dict[str, Any]] = field(default_factory=dict)
    lines: Dict[str, bytes] = field(default_factory=dict)  # id -> the record's line (with its newline)
    damaged: List[Tuple[int, str, bytes]] = field(default_factory=list)
    duplicates: List[Tuple[int, str, bytes]] = field(default_factory=list)
    torn: bytes = b""
    complete_length: int = 0  # bytes up to the last newline

    @property
    def clean(self) -> bool:
        return not self.damaged


@dataclass
class RepairReport:
    path: str
    kept: int
    dropped: List[Tuple[int, str]]
    torn_bytes: int
    dropped_file: Optional[str]

    def describe(self) -> str:
        if not self.dropped and not self.torn_bytes:
            return f"{self.path}: nothing to repair ({self.kept} valid records); resume with --resume"
        parts = [f"line {n}: {why}" for n, why in self.dropped[:5]]
        if len(self.dropped) > 5:
            parts.append(f"and {len(self.dropped) - 5} more")
        if self.torn_bytes:
            parts.append(f"an unfinished last line ({self.torn_bytes} bytes)")
        return (f"repaired {self.path}: kept {self.kept} valid records, dropped {len(self.dropped)} line{'' if len(self.dropped) == 1 else 's'}"
                f"{' and an unfinished last line' if self.torn_bytes else ''} ({'; '.join(parts)}); "
                f"the dropped bytes are in {self.dropped_file}; continue with --resume")


class ResultStore:
    """One sweep's results file. Use :meth:`open` to append; :meth:`load` to read."""

    def __init__(self, path: str):
        self.path = os.fspath(path)
        self._fd: Optional[int] = None
        self._length = 0  # bytes of complete records in the file (where a failed write is cut back to)
        self.records: Dict[str, Dict[str, Any]] = {}

    # reading -------------------------------------------------------------------------------
    def scan(self) -> Scan:
        """Read the whole file and classify every line (see the module docstring)."""
        out = Scan()
        if not os.path.exists(self.path):
            return out
        with open(self.path, "rb") as f:
            data = f.read()
        end = data.rfind(b"\n") + 1
        out.complete_length, out.torn = end, data[end:]
        for n, line in enumerate(data[:end].split(b"\n")[:-1], 1):
            if not line.strip():
                continue
            rec, why = check_record(line)
            if rec is None:
                out.damaged.append((n, why, line + b"\n"))
            elif rec["id"] in out.records:
                out.duplicates.append((n, f"a second record of point {rec['id']}", line + b"\n"))
            else:
                out.records[rec["id"]] = rec
                out.lines[rec["id"]] = line + b"\n"
        return out

    def load(self) -> Dict[str, Dict[str, Any]]:
        """Records by id; an unfinished last line (a kill during a write) is ignored.

        Raises:
            ScenarioError: a complete line is not a valid record (the file is damaged, or not ours).
        """
        scan = self.scan()
        if not scan.clean:
            n, why, _ = scan.damaged[0]
            extra = len(scan.damaged) - 1
            more = f" (and {extra} more bad line{'' if extra == 1 else 's'})" if extra else ""
            raise ScenarioError("resume", f"{shorten(self.path)} line {n} is {why}{more}; it holds "
                                f"{len(scan.records)} valid records: rerun with --repair to keep them and drop the "
                                "damaged lines, or choose another --out")
        self.records = scan.records
        return self.records

    # writing -------------------------------------------------------------------------------
    def open(self, resume: bool) -> Dict[str, Dict[str, Any]]:
        """Open for appending; returns the finished records (empty when not resuming). The caller
        holds the folder's lock (:func:`dcmpc.sweep.lock.folder_lock`).

        Raises:
            ScenarioError: the file exists with records and ``resume`` is False (nothing already
                computed is overwritten silently), or it is damaged (see :meth:`load`).
        """
        folder = os.path.dirname(os.path.abspath(self.path))
        os.makedirs(folder, exist_ok=True)
        if resume:
            self.load()
            length = self.scan().complete_length
            if os.path.exists(self.path) and os.path.getsize(self.path) != length:
                os.truncate(self.path, length)  # drop an unfinished last line before appending
        else:
            if os.path.exists(self.path) and os.path.getsize(self.path) > 0:
                raise ScenarioError("resume", f"{shorten(self.path)} already holds results; pass --resume to "
                                    "continue that sweep, or choose another --out")
            self.records = {}
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_CLOEXEC, 0o666)
        self._length = os.fstat(self._fd).st_size
        return dict(self.records)

    def append(self, record: Mapping[str, Any]) -> None:
        """Write one record as one line and fsync it; every byte is checked (see the module docstring).

        Raises:
            ScenarioError: the write failed (the file is cut back to its last complete record).
        """
        if self._fd is None:
            raise RuntimeError("ResultStore.append before open")
        data = (json.dumps(record, sort_keys=True, separators=(",", ":"), allow_nan=False) + "\n").encode()
        try:
            view = memoryview(data)
            while view:
                n = write(self._fd, view)
                if n <= 0:  # a regular file never legitimately writes nothing
                    raise OSError(errno.EIO, "write made no progress")
                view = view[n:]
            os.fsync(self._fd)
        except OSError as exc:
            self._cut_back()
            raise ScenarioError("out", f"cannot write {shorten(self.path)}: {exc.strerror or exc}; the "
                                f"{len(self.records)} points finished before are saved: free space and rerun with "
                                "--resume") from None
        self._length += len(data)
        self.records[record["id"]] = dict(record)

    def _cut_back(self) -> None:
        """After a failed write: remove whatever part of the record reached the file."""
        try:
            os.ftruncate(self._fd, self._length)
            os.fsync(self._fd)
        except OSError:
            pass  # then the torn record is the file's last line, which resume drops

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # repair --------------------------------------------------------------------------------
    def repair(self) -> RepairReport:
        """Rewrite the file with its valid records only (the first record of each id, in file
        order); the dropped lines and an unfinished last line go, verbatim, to ``<file>.dropped``
        (appended). Atomic: the file is replaced in one rename. The caller holds the folder's lock."""
        if not os.path.exists(self.path):
            raise ScenarioError("repair", f"no results file to repair: {shorten(self.path)}")
        scan = self.scan()
        dropped = sorted(scan.damaged + scan.duplicates)
        dropped_file = None
        if dropped or scan.torn:
            dropped_file = self.path + ".dropped"
            with open(dropped_file, "ab") as f:
                for _, _, line in dropped:
                    f.write(line)
                if scan.torn:
                    f.write(scan.torn + b"\n")
                f.flush()
                os.fsync(f.fileno())
            with atomic_open(self.path, "wb") as f:
                for line in scan.lines.values():
                    f.write(line)
        self.records = scan.records
        return RepairReport(shorten(self.path), len(scan.records), [(n, why) for n, why, _ in dropped],
                            len(scan.torn), dropped_file and shorten(dropped_file))

    # views ---------------------------------------------------------------------------------
    def canonical(self, order: Optional[Iterable[str]] = None) -> List[Dict[str, Any]]:
        """Records without ``timing``, in ``order`` of ids (default: sorted by id)."""
        ids = list(order) if order is not None else sorted(self.records)
        return [{k: v for k, v in self.records[i].items() if k != "timing"} for i in ids if i in self.records]
