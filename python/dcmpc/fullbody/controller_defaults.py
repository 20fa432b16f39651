"""The controller defaults of the whole-body plants and of their LIPFM comparisons.

The library's default NMPC holds a disturbance estimate (``disturbance_stages`` = 1, docs/formulation.md
§11): the DCM's change over the last control period that the LIPFM does not explain, as a CMP shift. On a
whole body that estimate also takes in the model error of the LIPFM itself (the CMP shift that explains
each millisecond of the unpushed G1 walk: 1.1 cm median, 16 cm p90, 31 cm p99), and the unpushed G1 walk
falls with it (docs/gap.md, "Full body"). So the full-body plants run the NMPC without it, and the LIPFM
column of a full-body comparison (``dcmpc max-push --robot NAME``, ``dcmpc fullbody map``) uses the same
controller. A value the scenario or the overrides give explicitly wins.
"""
from __future__ import annotations

from typing import Any, Dict, Mapping, Optional

#: dotted scenario keys of the NMPC on a whole body (applied where the scenario does not set them itself)
WHOLE_BODY_NMPC: Dict[str, Any] = {"controller.disturbance_stages": 0}


def whole_body_overrides(scenario: Any, overrides: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """``overrides`` plus WHOLE_BODY_NMPC for each key neither the scenario nor the overrides set
    (only when the scenario's controller is the NMPC; other controllers do not have these keys)."""
    from ..simulation import resolve

    ov = dict(overrides or {})
    sc = resolve(scenario, ov)
    if sc.controller.get("type") != "nmpc":
        return ov
    for key, value in WHOLE_BODY_NMPC.items():
        table, name = key.rsplit(".", 1)
        if key not in ov and name not in (sc.raw.get(table) or {}):
            ov[key] = value
    return ov
