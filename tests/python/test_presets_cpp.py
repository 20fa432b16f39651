"""The C++ Table I presets (dcmpc::preset, generated at build time from the TOML files by
cmake/generate_presets.py) agree with the Python presets: every field of the robot, gait, loop
settings and NMPC parameters the Python scenario builds from ``controller.preset = NAME``."""
import numpy as np
import pytest

from dcmpc import _core, presets
from dcmpc.controllers.nmpc import config
from dcmpc.scenario import load_scenario


def fields(obj, prefix=""):
    """Every data attribute of a bound struct, nested structs flattened ("limits.foot_speed_max")."""
    out = {}
    for name in dir(obj):
        if name.startswith("_"):
            continue
        value = getattr(obj, name)
        if callable(value) and not isinstance(value, (_core.NmpcVariant,)):
            continue
        if type(value).__module__.startswith("dcmpc") and not isinstance(value, _core.NmpcVariant):
            out.update(fields(value, f"{prefix}{name}."))
        else:
            out[prefix + name] = value
    return out


def python_preset(name):
    scenario = load_scenario({"controller": {"type": "nmpc", "preset": name}})
    core = scenario.core_parameters()
    return {"robot": core.robot, "gait": core.gait, "loop": core.settings,
            "nmpc": config.parameters(scenario.controller, core.robot, core.settings)}


def test_the_same_presets_in_the_same_order():
    assert list(_core.preset_names()) == list(presets.names("nmpc"))


@pytest.mark.parametrize("name", presets.names("nmpc"))
def test_cpp_preset_equals_python_preset(name):
    cpp = _core.preset(name)
    py = python_preset(name)
    assert cpp["name"] == name
    assert cpp["description"] == presets.read(name).description
    for part in ("robot", "gait", "loop", "nmpc"):
        a, b = fields(cpp[part]), fields(py[part])
        assert a.keys() == b.keys(), part
        assert len(a) >= 5, part
        for key in a:
            assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), f"{name}: {part}.{key}: {a[key]} != {b[key]}"


def test_a_preset_changes_what_it_names():
    # the comparison above can fail: the presets differ where their files do
    flat, point = _core.preset("flat-foot"), _core.preset("point-foot")
    assert flat["robot"].foot_length == 0.18 and point["robot"].foot_length == 0.0
    assert np.array_equal(point["nmpc"].limits.zmp_offset_max, [0.0, 0.0])
    assert np.array_equal(flat["nmpc"].limits.zmp_offset_max, [0.09, 0.065])
    assert _core.preset("experiment")["loop"].control_period == 0.002
    assert _core.preset("experiment")["nmpc"].horizon == 10


def test_unknown_preset_names_the_known_ones():
    with pytest.raises(ValueError, match="controller.preset: no preset 'flat-fot'; presets: flat-foot, point-foot"):
        _core.preset("flat-fot")
