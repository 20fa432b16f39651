"""Output folders (``--out DIR``): checked before any work starts, and written so that a folder
never mixes the files of two runs.

* :func:`check_out_dir`: a non-empty path that is (or can be made) a writable folder; else
  ScenarioError naming ``--out`` (exit 2 at the CLI) before anything is computed.
* :func:`make_out_dir`: create it (errors as above).
* :func:`check_out_file`: the same for ``--out FILE.json`` (``max-push``, ``bench``): a non-empty
  path that is not a folder, in a folder that is (or can be made) writable.
* :func:`write_set`: write one run's set of files (``simulate``: log.npz, summary.json, figure.png)
  into a temporary folder inside DIR, then move them in and delete this command's files that the
  new run did not write (an old figure.png after ``--no-figure``). If any write fails (a full disk)
  the temporary folder is removed and DIR keeps the previous run's complete set untouched.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from typing import Callable, Dict, Iterable

from .errors import ScenarioError
from .input_limits import shorten

KEY = "--out"


def check_out_dir(path, key: str = KEY) -> str:
    """``path`` if it is, or can be created as, a writable folder; else ScenarioError(key)."""
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path).strip():
        raise ScenarioError(key, f"must be a folder path, got {shorten(repr(path))}")
    path = os.fspath(path)
    problem = _folder_problem(path)
    if problem:
        raise ScenarioError(key, f"cannot write results to {shorten(path)}: {problem}")
    return path


def _folder_problem(path: str) -> str:
    """Why ``path`` cannot be (made) a writable folder ("" when it can)."""
    probe = os.path.abspath(path)
    while not os.path.exists(probe):  # the nearest existing ancestor decides
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    if not os.path.isdir(probe):
        return "not a folder" + ("" if probe == os.path.abspath(path) else f" ({shorten(probe)} is a file)")
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"{shorten(probe)} is not writable"
    return ""


def check_out_file(path, key: str = KEY) -> str:
    """``path`` if a file can be written there (not a folder; its folder is, or can be made, a
    writable folder); else ScenarioError(key). Checked before any work, like :func:`check_out_dir`."""
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path).strip():
        raise ScenarioError(key, f"must be a file path, got {shorten(repr(path))}")
    path = os.fspath(path)
    if os.path.isdir(path) or path.endswith(("/", os.sep)):
        raise ScenarioError(key, f"cannot write {shorten(path)}: it is a folder; give a file path (e.g. "
                            f"{shorten(os.path.join(path, 'result.json'))})")
    folder = os.path.dirname(os.path.abspath(path))
    problem = _folder_problem(folder)
    if problem.startswith("not a folder"):
        problem = f"{shorten(folder)} is not a folder" + problem[len("not a folder"):]
    if problem:
        raise ScenarioError(key, f"cannot write {shorten(path)}: {problem}")
    return path


def make_out_dir(path, key: str = KEY) -> str:
    """Check and create the folder (with its parents)."""
    path = check_out_dir(path, key)
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(key, f"cannot write results to {shorten(path)}: {exc.strerror or exc}") from None
    return path


def write_set(out_dir: str, writers: Dict[str, Callable[[str], None]], owned: Iterable[str]) -> Dict[str, str]:
    """Write ``writers`` (file name -> ``write(path)``) as one set into ``out_dir``; delete the files
    of ``owned`` (the names this command ever writes) that are not in the new set. Returns
    name -> final path. Raises OSError (after cleaning up) when a write fails."""
    os.makedirs(out_dir, exist_ok=True)
    staging = tempfile.mkdtemp(prefix=".dcmpc-tmp-", dir=out_dir)
    try:
        for name, write in writers.items():
            write(os.path.join(staging, name))
        for name in writers:
            os.replace(os.path.join(staging, name), os.path.join(out_dir, name))
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    for name in set(owned) - set(writers):
        with contextlib.suppress(FileNotFoundError):
            os.unlink(os.path.join(out_dir, name))
    return {name: os.path.join(out_dir, name) for name in writers}
