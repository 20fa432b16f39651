"""``manifest.json`` beside a reproduce run's results: what produced them.

It holds the package version, a fingerprint of the installed code (every file of the ``dcmpc``
package, the compiled core included) and the resolved settings of the run (grid, controllers,
resolution). A rerun into the same folder continues the run only when its manifest matches;
otherwise the new run goes to a fresh folder and says why (:func:`choose_folder`).
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from ...atomic import write_json
from ...version import __version__

MANIFEST_FILE = "manifest.json"


def code_fingerprint() -> str:
    """SHA-256 over the installed package's files (paths and contents, caches excluded)."""
    root = Path(__file__).resolve().parents[2]  # .../dcmpc
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc":
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def make(settings: Dict[str, Any]) -> Dict[str, Any]:
    return {"dcmpc_version": __version__, "code_fingerprint": code_fingerprint(), "settings": settings}


def read(folder: str) -> Optional[Dict[str, Any]]:
    try:
        with open(os.path.join(folder, MANIFEST_FILE), encoding="utf-8") as f:
            data = json.load(f)
        return data if isinstance(data, dict) else None
    except (OSError, ValueError):
        return None


def write(folder: str, manifest: Dict[str, Any]) -> None:
    write_json(os.path.join(folder, MANIFEST_FILE), manifest)


def differences(old: Optional[Dict[str, Any]], new: Dict[str, Any]) -> List[str]:
    """Why ``old`` is not the manifest of the same run (empty: it is)."""
    if old is None:
        return ["it has results but no readable manifest.json"]
    why = []
    if old.get("dcmpc_version") != new["dcmpc_version"]:
        why.append(f"dcmpc {old.get('dcmpc_version')} there, {new['dcmpc_version']} now")
    elif old.get("code_fingerprint") != new["code_fingerprint"]:
        why.append("the installed code changed since")
    for key in sorted(set(old.get("settings", {})) | set(new["settings"])):
        a, b = old.get("settings", {}).get(key), new["settings"].get(key)
        if a != b:
            why.append(f"{key}: {json.dumps(a)} there, {json.dumps(b)} now")
    return why


def has_results(folder: str) -> bool:
    return os.path.isdir(folder) and any(os.path.exists(os.path.join(folder, name))
                                         for name in ("sweep.jsonl", "results.json", MANIFEST_FILE))


def choose_folder(folder: str, manifest: Dict[str, Any], resume: bool) -> Tuple[str, bool, str]:
    """(folder to write, continue its sweep?, a line saying what was decided).

    An empty or new folder: start there. A folder whose manifest matches: continue it (whether or
    not ``resume`` was given). Otherwise: with ``resume`` a ValueError naming the differences;
    without, the first free ``folder-2``, ``folder-3``, ... and the reason.
    """
    if not has_results(folder):
        return folder, False, ""
    why = differences(read(folder), manifest)
    if not why:
        return folder, True, f"continuing the run in {folder} (same code and settings)"
    if resume:
        raise ValueError(f"{folder} holds another run's results ({'; '.join(why)}); without --resume the new run "
                         "goes to a fresh folder")
    n = 2
    while has_results(f"{folder}-{n}"):
        n += 1
    fresh = f"{folder}-{n}"
    return fresh, False, f"{folder} holds another run's results ({'; '.join(why)}): writing to {fresh} instead"
