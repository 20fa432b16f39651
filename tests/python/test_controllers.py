"""The controller registry: adding a controller type is adding one entry."""
import pytest

from dcmpc import ScenarioError, _core, controllers, load_scenario, simulate
from dcmpc.fields import ChoiceSet, Float


@pytest.fixture
def extra_type():
    """Register a test-only type (a 'none' controller with keys) and remove it afterwards."""
    entry = controllers.register(controllers.ControllerType(
        name="test_dummy",
        description="test only",
        keys={"weight": Float(2.0, "a weight", "", lo=0.0, hi=10.0),
              "disable": ChoiceSet((), "strategies to switch off", choices=("ankle", "hip", "step_time"))},
        build=lambda params, ctx: _core.NoReactionController(),
    ))
    yield entry
    controllers.unregister("test_dummy")


def test_builtin_types():
    assert list(controllers.controller_types())[:2] == ["none", "ankle"]


def test_a_registered_type_gets_validation_defaults_and_resolution(extra_type):
    sc = load_scenario({"controller": {"type": "test_dummy", "disable": ["hip"]}})
    assert sc.to_dict()["controller"] == {"type": "test_dummy", "weight": 2.0, "disable": ["hip"]}
    assert load_scenario(sc.to_dict()) == sc
    with pytest.raises(ScenarioError, match=r"controller.weight: must be in \[0, 10\]"):
        load_scenario({"controller": {"type": "test_dummy", "weight": 11}})
    with pytest.raises(ScenarioError, match="controller.disable: must not repeat"):
        load_scenario({"controller": {"type": "test_dummy", "disable": ["hip", "hip"]}})
    with pytest.raises(ScenarioError, match=r"controller.disable\[0\]: .*did you mean 'ankle'"):
        load_scenario({"controller": {"type": "test_dummy", "disable": ["ankel"]}})
    with pytest.raises(ScenarioError, match="it belongs to type 'test_dummy'"):
        load_scenario({"controller": {"type": "ankle", "weight": 1.0}})
    assert simulate({"controller": {"type": "test_dummy"}}).summary()["controller"] == "none"


def test_cpp_constructor_errors_become_scenario_errors():
    def bad_builder(params, ctx):
        p = _core.AnkleParameters()
        p.gain = -1.0
        return _core.AnkleController(p)

    controllers.register(controllers.ControllerType("test_bad", "", {}, bad_builder))
    try:
        with pytest.raises(ScenarioError, match="controller.gain") as info:
            load_scenario({"controller": {"type": "test_bad"}}).build_controller()
        assert info.value.key == "controller.gain"
    finally:
        controllers.unregister("test_bad")
