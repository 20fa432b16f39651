"""The ``none`` controller type: no reaction, the CMP stays on the planned foothold."""
from __future__ import annotations

from typing import Any, Dict

from .. import _core
from .registry import BuildContext, ControllerType, register


def build(params: Dict[str, Any], context: BuildContext):
    return _core.NoReactionController()


ENTRY = register(ControllerType(
    name="none",
    description="no reaction: the CMP stays on the planned foothold",
    keys={},
    build=build,
    order=0,
))
