"""dcmpc: real-time push-recovery control for bipedal robots (Python layer over the C++ core).

Public API::

    import dcmpc
    result = dcmpc.simulate("scenario.toml")          # or a dict of tables, or a Scenario
    result.summary()["recovered"], result["dcm_error_x"]
    result.save("out/run")                            # log.npz, summary.json, figure.png

    dcmpc.simulate({"controller": {"type": "nmpc", "preset": "point-foot"}})
    problems, result, outputs = dcmpc.record_problems({"controller": {"type": "nmpc"}}, every=25)
    dcmpc.NMPC("flat-foot").solve(problems[0]).zmp_offset
    dcmpc.max_push(controller="nmpc", direction=(1, 0), step=2, time=0.0)["max_force_N"]
"""
from .version import __version__
from . import _core  # noqa: F401
from ._core import ControllerInput, ControllerOutput, HorizonReference, Status, WalkerTargets  # noqa: E402,F401
from .errors import ScenarioError  # noqa: E402
from .scenario import Scenario, load_scenario  # noqa: E402
from .result import Result  # noqa: E402
from .simulation import simulate  # noqa: E402
from .recording import Recording, record_problems  # noqa: E402
from .controllers.nmpc.solver import NMPC, Solution, Stages  # noqa: E402
from .experiments.max_push import max_push  # noqa: E402

__all__ = ["simulate", "Result", "Scenario", "load_scenario", "ScenarioError", "record_problems", "Recording",
           "NMPC", "Solution", "Stages", "max_push", "ControllerInput", "ControllerOutput", "HorizonReference",
           "Status", "WalkerTargets", "__version__"]
