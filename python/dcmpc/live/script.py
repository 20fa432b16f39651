"""The push script of ``dcmpc live --script PUSHES.toml`` (headless runs, or scripted pushes in the viewer):

```toml
velocity = [0.2, 0.0, 0.0]   # optional: the walk command [m/s, m/s, rad/s] (else --walk-velocity)
[[push]]
at = 2.5                     # walk time [s], [0, 3600]
force = [0.0, -60.0]         # (fx, fy) [N, world frame], |f| <= 2000
duration = 0.1               # [s], (0, 2], default 0.1
[[controller]]               # optional: ask for a controller switch (takes effect at the next touchdown)
at = 4.0
type = "baseline"            # nmpc, baseline or ankle
[[velocity_change]]          # optional: a new walk command from this time on
at = 6.0
velocity = [0.0, 0.0, 0.0]
```
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, List, Optional, Tuple

from ..errors import ScenarioError
from ..scenario import read_toml
from .session import CONTROLLERS, Push


@dataclass
class Script:
    velocity: Optional[Tuple[float, float, float]] = None
    pushes: List[Push] = field(default_factory=list)
    switches: List[Tuple[float, str]] = field(default_factory=list)
    velocity_changes: List[Tuple[float, Tuple[float, float, float]]] = field(default_factory=list)


def _number(key: str, v: Any, lo: float, hi: float, lo_open: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or \
            (v <= lo if lo_open else v < lo) or v > hi:
        raise ScenarioError(key, f"must be a number in {'(' if lo_open else '['}{lo:g}, {hi:g}], got {v!r}")
    return float(v)


def _vector(key: str, v: Any, n: int, bound: float) -> Tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise ScenarioError(key, f"must be a list of {n} numbers, got {v!r}")
    return tuple(_number(f"{key}[{i}]", x, -bound, bound) for i, x in enumerate(v))


def _table_list(doc: dict, key: str) -> list:
    items = doc.get(key, [])
    if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
        raise ScenarioError(key, "must be an array of tables ([[" + key + "]])")
    return items


def parse_script(doc: dict) -> Script:
    allowed = {"velocity", "push", "controller", "velocity_change"}
    for k in doc:
        if k not in allowed:
            raise ScenarioError(k, f"unknown key; allowed: {', '.join(sorted(allowed))}")
    s = Script()
    if "velocity" in doc:
        s.velocity = _vector("velocity", doc["velocity"], 3, 1.0)
    for i, p in enumerate(_table_list(doc, "push")):
        key = f"push[{i}]"
        for k in p:
            if k not in ("at", "force", "duration"):
                raise ScenarioError(f"{key}.{k}", "unknown key; allowed: at, force, duration")
        if "at" not in p or "force" not in p:
            raise ScenarioError(key, "needs at [s] and force [N]")
        at = _number(f"{key}.at", p["at"], 0.0, 3600.0)
        force = _vector(f"{key}.force", p["force"], 2, 2000.0)
        if math.hypot(*force) > 2000.0:
            raise ScenarioError(f"{key}.force", f"|force| must be at most 2000 N, got {math.hypot(*force):.0f}")
        duration = _number(f"{key}.duration", p.get("duration", 0.1), 0.0, 2.0, lo_open=True)
        s.pushes.append(Push(at, (force[0], force[1]), duration, "script"))
    for i, c in enumerate(_table_list(doc, "controller")):
        key = f"controller[{i}]"
        if c.get("type") not in CONTROLLERS:
            raise ScenarioError(f"{key}.type", f"must be one of {', '.join(CONTROLLERS)}, got {c.get('type')!r}")
        s.switches.append((_number(f"{key}.at", c.get("at"), 0.0, 3600.0), c["type"]))
    for i, c in enumerate(_table_list(doc, "velocity_change")):
        key = f"velocity_change[{i}]"
        s.velocity_changes.append((_number(f"{key}.at", c.get("at"), 0.0, 3600.0),
                                   _vector(f"{key}.velocity", c.get("velocity"), 3, 1.0)))
    return s


def load_script(path: str) -> Script:
    return parse_script(read_toml(path))
