"""Controller registry: ``[controller] type = "..."`` -> a compiled ``dcmpc._core`` controller.

Adding a controller type is adding one :class:`ControllerType` entry (with :func:`register`): its
name, a one-line description, its allowed TOML keys (typed, ranged :mod:`dcmpc.fields`), optional
sub-tables (``[controller.weights]``) and a builder. Everything else (TOML validation with
suggestions, ``resolved`` dicts, CLI choices ``--controller``, summaries) follows from the entry.
The NMPC (:mod:`dcmpc.nmpc.config`) is the full example::

    register(ControllerType(
        name="nmpc",
        description="seamless NMPC (ankle, hip, step position and timing)",
        keys={
            "preset": Choice("flat-foot", "Table I preset", choices=presets.names()),
            "variant": Choice("consistent", "formulation variant", choices=("consistent", "reference")),
            "disable": ChoiceSet((), "strategies to switch off", choices=("ankle", "hip", ...)),
        },
        subtables={"weights": WEIGHTS, "limits": LIMITS},
        build=_build_nmpc,          # (params: dict, context: BuildContext) -> _core.Controller
        underlay=_preset_tables,    # raw [controller] -> raw tables placed below the scenario's
        summary=_summary_fields,    # (params, scenario) -> extra summary.json fields
    ))
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Mapping, Optional

from . import _core
from .errors import ScenarioError
from .fields import Choice, Field, Float, Table, got, unknown_key_error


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
    """

    name: str
    description: str
    keys: Mapping[str, Field]
    build: Callable[[Dict[str, Any], BuildContext], Any]
    check: Optional[Callable[[Dict[str, Any], Mapping[str, dict]], None]] = None
    subtables: Mapping[str, Table] = field(default_factory=dict)
    underlay: Optional[Callable[[Mapping[str, Any]], Mapping[str, dict]]] = None
    summary: Optional[Callable[[Dict[str, Any], Any], Dict[str, Any]]] = None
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


def controller_types() -> Dict[str, ControllerType]:
    """The registered controller types, in registration order."""
    return dict(_REGISTRY)


def get(name: str) -> ControllerType:
    return _REGISTRY[name]


def type_field(default: str) -> Choice:
    return Choice(default, "controller type", choices=tuple(_REGISTRY))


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
            owners = [n for n, e in _REGISTRY.items() if k in e.names()]
            if owners:
                raise ScenarioError(f"controller.{k}", f"not a key of controller type '{name}' "
                                    f"(it belongs to type '{owners[0]}'); keys of '{name}': "
                                    + ", ".join(entry.names()))
            raise unknown_key_error(f"controller.{k}", str(k), entry.names())
    params = entry.table.parse({k: v for k, v in raw.items() if k != "type"})
    return {"type": name, **params}


def type_name_of(raw: Mapping[str, Any], default_type: str) -> str:
    """The validated ``controller.type`` of a raw ``[controller]`` table."""
    return type_field(default_type).parse(raw.get("type", default_type), "controller.type")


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


#: controller types whose parameters carry NMPC-style limits (``.limits``)
LIMITED_TYPES = ("nmpc", "baseline")


def limited_parameters(scenario: Any) -> Any:
    """The ``_core`` parameters (``NmpcParameters`` / ``BaselineParameters``, with ``.limits``) of a
    scenario whose controller is nmpc or baseline, exactly as the controller is built with them."""
    from .baseline import config as baseline_config
    from .nmpc import config as nmpc_config

    kind = scenario.controller["type"]
    if kind not in LIMITED_TYPES:
        raise ScenarioError("controller.type", f"must be one of {', '.join(LIMITED_TYPES)} here, got {kind!r}")
    core = scenario.core_parameters()
    module = nmpc_config if kind == "nmpc" else baseline_config
    return module.parameters(scenario.controller, core.robot, core.settings)


# ---------------------------------------------------------------------------------------------
# Built-in controllers


def _build_none(params: Dict[str, Any], context: BuildContext):
    return _core.NoReactionController()


def _build_ankle(params: Dict[str, Any], context: BuildContext):
    p = _core.AnkleParameters()
    p.law = getattr(_core.AnkleLaw, params["law"])
    p.gain = params["gain"]
    p.min_remaining_time = params["min_remaining_time"]
    p.omega = context.robot.omega()
    return _core.AnkleController(p)


register(ControllerType(
    name="none",
    description="no reaction: the CMP stays on the planned foothold",
    keys={},
    build=_build_none,
))

register(ControllerType(
    name="ankle",
    description="DCM feedback through the control ZMP only (ankle strategy), saturated to the foot",
    keys={
        "law": Choice("deadbeat", "deadbeat: zero DCM error at the planned step end; proportional: gain * error",
                      choices=("deadbeat", "proportional")),
        "gain": Float(3.0, "gain of the proportional law (unused by deadbeat)", "", lo=0.0, hi=100.0),
        "min_remaining_time": Float(0.025, "floor of the remaining step time in the deadbeat law", "s",
                                    lo=1e-3, hi=1.0),
    },
    build=_build_ankle,
))


from .nmpc import config as _nmpc_config  # noqa: E402,F401  (registers "nmpc")
from .baseline import config as _baseline_config  # noqa: E402,F401  (registers "baseline")
