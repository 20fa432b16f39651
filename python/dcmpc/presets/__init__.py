"""Table I presets of the ``nmpc`` controller: TOML data files next to this module.

A preset file holds a one-line ``description`` and any of the scenario tables ``[robot]``,
``[controller]`` (NMPC keys except ``type``, ``preset`` and ``variant``, with the sub-tables
``[controller.weights]`` / ``[controller.limits]``) and ``[simulation]``. Its values sit between the
built-in defaults and the scenario file: defaults < preset < scenario file < CLI flags. This module
only finds and reads the files; :func:`dcmpc.nmpc.config.load_preset` validates them with the
scenario schema.

Files (one per Table I row): ``flat-foot`` (the default), ``point-foot``, ``fig5-ankle``,
``fig5-hip``, ``fig5-step-position``, ``fig5-step-timing``, ``experiment``.
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any, Dict, Tuple

from ..errors import ScenarioError
from ..fields import got

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python < 3.11 only
    import tomli as tomllib

PRESET_DIR = os.path.dirname(os.path.abspath(__file__))

#: Table I order (listing order); files not named here are listed after these, alphabetically.
TABLE_I_ORDER = ("flat-foot", "point-foot", "fig5-ankle", "fig5-hip", "fig5-step-position", "fig5-step-timing",
                 "experiment")

#: Tables a preset may contain.
PRESET_TABLES = ("robot", "controller", "simulation")


@dataclass(frozen=True)
class PresetFile:
    """One preset as read from disk (not yet validated against the schema).

    Attributes:
        name: file name without ``.toml`` (the value of ``controller.preset``).
        description: one line for ``dcmpc presets``.
        path: absolute path of the file.
        tables: raw tables (``robot``, ``controller``, ``simulation``), as written.
    """

    name: str
    description: str
    path: str
    tables: Dict[str, Any]


def names() -> Tuple[str, ...]:
    """Names of the packaged presets, Table I order first."""
    found = sorted(f[:-5] for f in os.listdir(PRESET_DIR) if f.endswith(".toml"))
    return tuple([n for n in TABLE_I_ORDER if n in found] + [n for n in found if n not in TABLE_I_ORDER])


def path(name: str) -> str:
    """Absolute path of preset ``name`` (whether or not it exists)."""
    return os.path.join(PRESET_DIR, f"{name}.toml")


def read(name: str) -> PresetFile:
    """Read one preset file and check its top level (description + allowed tables only)."""
    p = path(name)
    try:
        with open(p, "rb") as f:
            raw = tomllib.load(f)
    except FileNotFoundError:
        raise ScenarioError("controller.preset", f"no preset file {p}") from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(p, f"cannot read preset: {exc}") from None
    description = raw.pop("description", "")
    if not isinstance(description, str) or "\n" in description:
        raise ScenarioError(f"{p}: description", f"must be a one-line string, got {got(description)}")
    for key, value in raw.items():
        if key not in PRESET_TABLES:
            raise ScenarioError(f"{p}: {key}", "a preset may only contain description, " + ", ".join(
                f"[{t}]" for t in PRESET_TABLES) + " (gait and push belong to the scenario)")
        if not isinstance(value, dict):
            raise ScenarioError(f"{p}: {key}", f"must be a table, got {got(value)}")
    return PresetFile(name, description, p, raw)
