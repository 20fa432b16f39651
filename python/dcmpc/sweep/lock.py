"""One process at a time per output folder: an exclusive ``flock`` on ``DIR/.dcmpc.lock``.

The kernel releases a ``flock`` when the process that holds it exits, however it exits (``kill -9``
included), so a killed sweep never leaves a stale lock behind and ``--resume`` after a crash just
works. A second run on the same folder while the first is alive is refused with a message naming
the holder (its command line, pid, host and start time, which the holder writes into the lock file).
The lock is re-entrant within a process (``reproduce`` holds it for the whole run; the sweeps it
starts take it again), and the descriptor is not inherited by worker processes.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import sys
import threading
import time
from typing import Dict, Iterator, Tuple

from ..errors import ScenarioError
from ..input_limits import shorten

LOCK_NAME = ".dcmpc.lock"
_held: Dict[str, Tuple[int, int]] = {}  # real folder path -> (fd, depth)
_guard = threading.Lock()


def _holder_line() -> str:
    program = sys.argv[0] if sys.argv and sys.argv[0] else "python"
    dcmpc = program.endswith("dcmpc") or program.endswith(os.path.join("dcmpc", "__main__.py"))
    command = shorten(" ".join(["dcmpc" if dcmpc else os.path.basename(program), *sys.argv[1:]]), 80)
    return f"'{command}' (pid {os.getpid()} on {socket.gethostname()}, since {time.strftime('%Y-%m-%d %H:%M:%S')})"


@contextlib.contextmanager
def folder_lock(folder: str, key: str = "out") -> Iterator[None]:
    """Hold the folder's lock for the ``with`` block; ScenarioError(key) when another process holds it."""
    real = os.path.realpath(folder)
    with _guard:
        if real in _held:
            fd, depth = _held[real]
            _held[real] = (fd, depth + 1)
            acquired = False
        else:
            acquired = True
    if acquired:
        path = os.path.join(real, LOCK_NAME)
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            raise ScenarioError(key, f"cannot use {shorten(folder)}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 400, 0).decode("utf-8", "replace").strip() or "another process"
            os.close(fd)
            raise ScenarioError(key, f"{shorten(folder)} is in use by {holder}; wait for it to finish "
                                "(or stop it), or choose another --out") from None
        except OSError as exc:
            os.close(fd)
            raise ScenarioError(key, f"cannot lock {shorten(folder)}: {exc.strerror or exc}") from None
        with contextlib.suppress(OSError):  # who holds it (informative only)
            os.ftruncate(fd, 0)
            os.pwrite(fd, (_holder_line() + "\n").encode(), 0)
        with _guard:
            _held[real] = (fd, 1)
    try:
        yield
    finally:
        with _guard:
            fd, depth = _held[real]
            if depth > 1:
                _held[real] = (fd, depth - 1)
            else:
                del _held[real]
                with contextlib.suppress(OSError):
                    os.ftruncate(fd, 0)
                os.close(fd)  # releases the flock
