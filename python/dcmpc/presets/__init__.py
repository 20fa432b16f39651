"""Controller presets (Table I rows): TOML data files next to this module.

A preset file holds a one-line ``description`` and any of the scenario tables ``[robot]``,
``[controller]`` (NMPC keys except ``type``, ``preset`` and ``variant``, with the sub-tables
``[controller.weights]`` / ``[controller.limits]``) and ``[simulation]``. Its values sit between the
built-in defaults and the scenario file: defaults < preset < scenario file < CLI flags. This module
only finds and reads the files; :func:`dcmpc.controllers.nmpc.config.load_preset` validates them with the
scenario schema.

Files (one per Table I row): ``flat-foot`` (the default), ``point-foot``, ``fig5-ankle``,
``fig5-hip``, ``fig5-step-position``, ``fig5-step-timing``, ``experiment``.

Every preset belongs to one controller type: a file may declare ``controller_type = "baseline"``
at the top level (default ``"nmpc"``). :func:`names` lists one type's presets, and
:class:`PresetChoice` rejects another type's preset with an error naming the key and the owner,
so an ``nmpc`` preset cannot be used by the ``baseline`` controller and vice versa.
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

from ..errors import ScenarioError
from ..fields import Choice, got, show

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python < 3.11 only
    import tomli as tomllib

PRESET_DIR = os.path.dirname(os.path.abspath(__file__))

#: Table I order (listing order); files not named here are listed after these, alphabetically.
TABLE_I_ORDER = ("flat-foot", "point-foot", "fig5-ankle", "fig5-hip", "fig5-step-position", "fig5-step-timing",
                 "experiment")

#: The controller type of a preset file that does not declare ``controller_type``.
DEFAULT_CONTROLLER_TYPE = "nmpc"

#: Tables a preset may contain.
PRESET_TABLES = ("robot", "gait", "controller", "simulation")


@dataclass(frozen=True)
class PresetFile:
    """One preset as read from disk (not yet validated against the schema).

    Attributes:
        name: file name without ``.toml`` (the value of ``controller.preset``).
        description: one line for ``dcmpc presets``.
        path: absolute path of the file.
        tables: raw tables (``robot``, ``controller``, ``simulation``), as written.
        controller_type: the controller type the preset is for (``nmpc`` unless declared).
    """

    name: str
    description: str
    path: str
    tables: Dict[str, Any]
    controller_type: str = DEFAULT_CONTROLLER_TYPE


def names(controller_type: Optional[str] = DEFAULT_CONTROLLER_TYPE) -> Tuple[str, ...]:
    """Names of the packaged presets of ``controller_type`` (None: all), Table I order first."""
    found = sorted(f[:-5] for f in os.listdir(PRESET_DIR) if f.endswith(".toml"))
    if controller_type is not None:
        found = [n for n in found if owner(n) == controller_type]
    return tuple([n for n in TABLE_I_ORDER if n in found] + [n for n in found if n not in TABLE_I_ORDER])


def owner(name: str) -> Optional[str]:
    """The controller type preset ``name`` is for, or None if there is no such (readable) file."""
    try:
        with open(path(name), "rb") as f:
            value = tomllib.load(f).get("controller_type", DEFAULT_CONTROLLER_TYPE)
    except (OSError, tomllib.TOMLDecodeError):
        return None
    return value if isinstance(value, str) else None


@dataclass(frozen=True)
class PresetChoice(Choice):
    """``controller.preset`` of one controller type: another type's preset is rejected by name."""

    controller_type: str = DEFAULT_CONTROLLER_TYPE

    def parse(self, value: Any, key: str) -> str:
        if isinstance(value, str) and value not in self.choices:
            other = owner(value)
            if other is not None and other != self.controller_type:
                raise ScenarioError(key, f"preset {show(value)} is for controller type '{other}', not "
                                    f"'{self.controller_type}'; presets of '{self.controller_type}': "
                                    + ", ".join(self.choices))
        return super().parse(value, key)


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
    controller_type = raw.pop("controller_type", DEFAULT_CONTROLLER_TYPE)
    if not isinstance(controller_type, str):
        raise ScenarioError(f"{p}: controller_type", f"must be a string, got {got(controller_type)}")
    if not isinstance(description, str) or "\n" in description:
        raise ScenarioError(f"{p}: description", f"must be a one-line string, got {got(description)}")
    for key, value in raw.items():
        if key not in PRESET_TABLES:
            raise ScenarioError(f"{p}: {key}", "a preset may only contain description, controller_type, " + ", ".join(
                f"[{t}]" for t in PRESET_TABLES) + " (the push belongs to the scenario)")
        if not isinstance(value, dict):
            raise ScenarioError(f"{p}: {key}", f"must be a table, got {got(value)}")
    return PresetFile(name, description, p, raw, controller_type)


def load_for(name: str, controller_type: str, reserved: Tuple[str, ...], checks: Dict[str, Any]) -> PresetFile:
    """Read preset ``name`` for ``controller_type`` and validate it.

    ``reserved``: ``[controller]`` keys a preset may not set (they are chosen by the scenario);
    ``checks``: table name -> schema table (``.parse(dict)``) each present table must satisfy.
    Errors name the key and the preset's file.
    """
    preset = read(name)
    if preset.controller_type != controller_type:
        raise ScenarioError("controller.preset", f"preset '{name}' is for controller type "
                            f"'{preset.controller_type}', not '{controller_type}' ({preset.path})")
    try:
        ctrl = preset.tables.get("controller", {})
        for k in reserved:
            if k in ctrl:
                raise ScenarioError(f"controller.{k}", "cannot be set by a preset (it is chosen by the scenario)")
        for table, schema in checks.items():
            schema.parse(preset.tables.get(table, {}) if table == "controller" else preset.tables.get(table))
    except ScenarioError as exc:
        raise ScenarioError(exc.key, f"{exc.reason} (in preset '{name}', {preset.path})") from None
    return preset
