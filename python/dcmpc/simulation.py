"""``simulate(scenario) -> Result``: one closed-loop walk of the C++ core."""
from __future__ import annotations

import time
from typing import Any, Mapping, Optional

from . import _core
from .errors import ScenarioError
from .result import Result
from .scenario import CoreParameters, Scenario, Source, load_scenario


def simulate(scenario: Source = None, overrides: Optional[Mapping[str, Any]] = None) -> Result:
    """Run one walk.

    Args:
        scenario: a :class:`Scenario`, a dict of tables, a TOML file path, or None (defaults).
        overrides: dotted keys applied on top (see :func:`load_scenario`), e.g.
            ``simulate("walk.toml", {"push.force": [100, 0], "controller.type": "none"})``.

    Raises:
        ScenarioError: invalid scenario (also when the C++ constructor rejects a parameter).
    """
    sc = resolve(scenario, overrides)
    core = sc.core_parameters()
    return run_walk(sc, core, sc.build_controller(core))


def resolve(scenario: Source, overrides: Optional[Mapping[str, Any]] = None) -> Scenario:
    """The validated scenario (a Scenario without overrides is used as it is)."""
    return scenario if isinstance(scenario, Scenario) and not overrides else load_scenario(scenario, overrides)


def run_walk(sc: Scenario, core: CoreParameters, controller: Any) -> Result:
    """Run the walk of ``sc`` with an already built ``_core`` controller (``core``: its parameters).

    With a ``[faults]`` table the controller is wrapped in ``_core.FaultInjectingController``; the
    summary then has a ``faults`` entry (what was injected, and ``unsafe_commands``: commands of
    the controller that were non-finite or outside the support region / hip interval, replaced).
    """
    runner = controller
    try:
        settings = sc.fault_settings()
        if settings is not None:
            runner = _core.FaultInjectingController(controller, settings)
        if core.walk is not None:
            sim = _core.WalkingSimulation(core.robot, core.gait, core.walk, core.pushes, core.settings, runner)
        else:
            sim = _core.WalkingSimulation(core.robot, core.plan if core.plan is not None else core.gait, core.pushes,
                                          core.settings, runner)
    except ValueError as exc:  # C++ validation (messages name the field); Python checks should catch these first
        raise ScenarioError.from_message(str(exc)) from exc
    start = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - start
    summary = sim.summary()
    if runner is not controller:
        summary["faults"] = runner.stats()
    return Result(sc, controller.name, sim.log(), sim.channels(), sim.footholds(), sim.nominal_footholds(),
                  sim.nominal_phase_start_times(), summary, wall)
