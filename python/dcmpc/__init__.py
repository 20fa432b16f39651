"""dcmpc: real-time push-recovery control for bipedal robots (Python layer over the C++ core).

Public API::

    import dcmpc
    result = dcmpc.simulate("scenario.toml")          # or a dict of tables, or a Scenario
    result.summary()["recovered"], result["dcm_error_x"]
    result.save("out/run")                            # log.npz, summary.json, figure.png
"""
__version__ = "0.1.0"

from . import _core  # noqa: E402,F401
from .errors import ScenarioError  # noqa: E402
from .scenario import Scenario, load_scenario  # noqa: E402
from .result import Result  # noqa: E402
from .simulation import simulate  # noqa: E402

__all__ = ["simulate", "Result", "Scenario", "load_scenario", "ScenarioError", "__version__"]
