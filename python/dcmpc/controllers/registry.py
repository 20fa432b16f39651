"""The controller registry: ``[controller] type = "..."`` -> a compiled ``dcmpc._core`` controller.

The registry knows no controller. Each controller type registers itself with :func:`register`
from its own module in :mod:`dcmpc.controllers` (``none.py``, ``ankle.py``, ``nmpc/config.py``,
``baseline/config.py``); importing :mod:`dcmpc.controllers` imports them all, so adding a
controller type is adding one module there. An entry holds the type's name, a one-line
description, its allowed TOML keys (typed, ranged :mod:`dcmpc.fields`), optional sub-tables
(``[controller.weights]``) and hooks; everything else (TOML validation with suggestions,
``resolved`` dicts, the CLI's ``--controller`` choices, summaries) follows from the entry.
``dcmpc/controllers/ankle.py`` is the smallest full example::

    register(ControllerType(
        name="ankle",
        description="DCM feedback through the control ZMP only (ankle strategy), saturated to the foot",
        keys={"law": Choice("deadbeat", "...", choices=("deadbeat", "proportional")), ...},
        build=build,                 # (params: dict, context: BuildContext) -> _core.Controller
    ))

``nmpc/config.py`` also uses ``check``, ``subtables``, ``underlay`` (its Table I presets),
``summary`` and ``parameters``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Mapping, Optional

from ..errors import ScenarioError
from ..fields import Choice, Field, Table, got, unknown_key_error


@dataclass(frozen=True)
class BuildContext:
    """What a controller builder may read: the validated C++ parameter objects of the scenario."""

    robot: Any  # _core.RobotParameters
    gait: Any  # _core.GaitParameters
    settings: Any  # _core.LoopSettings


@dataclass(frozen=True)
class ControllerType:
    """One registry entry.

    Attributes:
        name: value of ``controller.type`` (also the CLI ``--controller`` choice).
        description: one line for help texts.
        keys: TOML keys of ``[controller]`` besides ``type``, with types, ranges and defaults.
        build: ``build(params, context) -> _core.Controller``; ``params`` holds every key of
            ``keys`` (validated, defaults filled in). May raise ScenarioError for rules that
            involve other tables (``context``).
        check: optional cross-table check ``check(params, scenario_tables) -> None`` run at load
            time (raise ScenarioError); ``scenario_tables`` maps table name -> validated dict.
        subtables: sub-tables of ``[controller]`` (``[controller.weights]``); their values are
            dicts in ``params``.
        underlay: optional ``underlay(raw_controller_table) -> {table: raw dict}``: raw tables
            (``robot``, ``controller``, ``simulation``, ...) merged *below* the scenario's own
            values before validation (presets: defaults < underlay < scenario < overrides).
        summary: optional ``summary(params, scenario) -> dict`` of extra ``summary.json`` fields.
        order: place in listings (``--controller`` choices, error messages), lowest first.
        parameters: optional ``parameters(params, robot, settings) -> _core parameters`` for types
            whose compiled parameters carry NMPC-style limits (``.limits``): the object the
            controller is built from (used by :func:`limited_parameters`).
    """

    name: str
    description: str
    keys: Mapping[str, Field]
    build: Callable[[Dict[str, Any], BuildContext], Any]
    check: Optional[Callable[[Dict[str, Any], Mapping[str, dict]], None]] = None
    subtables: Mapping[str, Table] = field(default_factory=dict)
    underlay: Optional[Callable[[Mapping[str, Any]], Mapping[str, dict]]] = None
    summary: Optional[Callable[[Dict[str, Any], Any], Dict[str, Any]]] = None
    parameters: Optional[Callable[[Mapping[str, Any], Any, Any], Any]] = None
    order: int = 100
    table: Table = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if "type" in self.keys or "type" in self.subtables:
            raise ValueError("'type' is reserved")
        object.__setattr__(self, "table", Table("controller", dict(self.keys), dict(self.subtables)))

    def names(self) -> list:
        """Every key of ``[controller]`` for this type (including ``type`` and sub-tables)."""
        return ["type", *self.keys, *self.subtables]


_REGISTRY: Dict[str, ControllerType] = {}


def register(entry: ControllerType) -> ControllerType:
    """Add (or replace) a controller type."""
    _REGISTRY[entry.name] = entry
    return entry


def unregister(name: str) -> None:
    """Remove a controller type (tests that register a temporary one)."""
    _REGISTRY.pop(name, None)


def controller_types() -> Dict[str, ControllerType]:
    """The registered controller types, by ``order`` (then registration)."""
    return dict(sorted(_REGISTRY.items(), key=lambda kv: kv[1].order))


def get(name: str) -> ControllerType:
    return _REGISTRY[name]


def type_field(default: str) -> Choice:
    return Choice(default, "controller type", choices=tuple(controller_types()))


def parse_table(raw: Any, default_type: str) -> dict:
    """Validate a raw ``[controller]`` table: ``type`` first, then that type's keys."""
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ScenarioError("controller", f"must be a table, got {got(raw)}")
    name = type_name_of(raw, default_type)
    entry = _REGISTRY[name]
    for k in raw:
        if k not in entry.names():
            owners = [n for n, e in controller_types().items() if k in e.names()]
            if owners:
                raise ScenarioError(f"controller.{k}", f"not a key of controller type '{name}' "
                                    f"(it belongs to type '{owners[0]}'); keys of '{name}': "
                                    + ", ".join(entry.names()))
            raise unknown_key_error(f"controller.{k}", str(k), entry.names())
    params = entry.table.parse({k: v for k, v in raw.items() if k != "type"})
    return {"type": name, **params}


def type_name_of(raw: Mapping[str, Any], default_type: str) -> str:
    """The validated ``controller.type`` of a raw ``[controller]`` table. Without a ``type``, the
    table's keys imply it: the default type when it has every key given (and the preset, if one is
    given, is one of its presets), else the one type that has (``preset = "baseline-flat-foot"``
    means baseline); with no such type, the default (its validation then names the key)."""
    if "type" in raw:
        return type_field(default_type).parse(raw["type"], "controller.type")
    types = controller_types()

    def fits(entry: ControllerType) -> bool:
        if not all(k in entry.names() for k in raw):
            return False
        if "preset" not in raw:
            return True
        return raw["preset"] in getattr(entry.keys.get("preset"), "choices", ())

    if default_type in types and fits(types[default_type]):
        return default_type
    fitting = [name for name, entry in types.items() if fits(entry)]
    return fitting[0] if len(fitting) == 1 else default_type


def underlay(raw_tables: Mapping[str, Any], default_type: str) -> Dict[str, dict]:
    """The raw tables the scenario's controller type places below the scenario (see ControllerType)."""
    raw = raw_tables.get("controller")
    raw = {} if raw is None else raw
    if not isinstance(raw, Mapping):
        return {}  # parse_table reports it
    entry = _REGISTRY[type_name_of(raw, default_type)]
    return dict(entry.underlay(raw)) if entry.underlay else {}


def summary_fields(values: Mapping[str, Any], scenario: Any) -> Dict[str, Any]:
    """Extra summary fields of the controller type (empty for types without a summary hook)."""
    entry = _REGISTRY[values["type"]]
    if entry.summary is None:
        return {}
    return entry.summary({k: v for k, v in values.items() if k != "type"}, scenario)


def to_plain(values: Mapping[str, Any]) -> dict:
    entry = _REGISTRY[values["type"]]
    return {"type": values["type"], **entry.table.to_plain(values)}


def build(values: Mapping[str, Any], context: BuildContext):
    """Construct the compiled controller; C++ constructor errors become ScenarioError."""
    entry = _REGISTRY[values["type"]]
    params = {k: v for k, v in values.items() if k != "type"}
    try:
        return entry.build(params, context)
    except ValueError as exc:  # C++ std::invalid_argument, already "field: message"
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError.from_message(str(exc)) from exc


def limited_types() -> tuple:
    """The registered types whose compiled parameters carry NMPC-style limits (``parameters`` hook)."""
    return tuple(n for n, e in controller_types().items() if e.parameters is not None)


def limited_parameters(scenario: Any) -> Any:
    """The ``_core`` parameters (with ``.limits``) of a scenario whose controller type has a
    ``parameters`` hook (nmpc, baseline), exactly as the controller is built with them."""
    kind = scenario.controller["type"]
    entry = _REGISTRY[kind]
    if entry.parameters is None:
        raise ScenarioError("controller.type", f"must be one of {', '.join(limited_types())} here, got {kind!r}")
    core = scenario.core_parameters()
    return entry.parameters({k: v for k, v in scenario.controller.items() if k != "type"}, core.robot, core.settings)
