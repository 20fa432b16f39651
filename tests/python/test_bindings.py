"""The bound classes of dcmpc._core (ControllerInput, ControllerOutput, HorizonReference, WalkerTargets):
they carry the same values as the dict/row forms they replace, the installed package ships the
stubgen stubs (``_core.pyi``) with ``py.typed``, and ``mypy`` accepts the examples against them (and
rejects a misspelt field, so the check is real)."""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import dcmpc
from dcmpc import _core
from dcmpc.simulation import resolve

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = Path(dcmpc.__file__).parent
BOUND = ("ControllerInput", "ControllerOutput", "HorizonReference", "WalkerTargets", "Status", "Support")


@pytest.fixture(scope="module")
def recording():
    return dcmpc.record_problems({"controller": {"type": "nmpc"}, "push": {"force": [250.0, 0.0]}}, every=400)


def test_installed_package_ships_the_stub_naming_the_bound_classes():
    stub = PACKAGE / "_core.pyi"
    assert stub.is_file(), f"{stub} missing: the wheel must ship the stubgen output"
    assert (PACKAGE / "py.typed").is_file()
    text = stub.read_text()
    for name in BOUND + ("Walker", "NmpcController", "Controller"):
        assert f"class {name}" in text, name
    # the signatures name the bound classes, not C++ types
    assert "def compute(self, input: ControllerInput) -> ControllerOutput" in text
    assert "-> WalkerTargets | None" in text
    signatures = [line for line in text.splitlines() if line.lstrip().startswith("def ")]
    assert not [line for line in signatures if "::" in line]  # no C++ type left unbound


def test_controller_input_round_trips_the_problem_dict(recording):
    problems, _, _ = recording
    for p in problems[:5]:
        ci = _core.ControllerInput.from_dict(p)
        d = ci.to_dict()
        assert sorted(d) == sorted(p)
        for k, v in p.items():
            np.testing.assert_array_equal(np.asarray(d[k]), np.asarray(v), err_msg=k)
        assert ci.horizon is not None and ci.horizon.length == len(p["horizon_dcm"])
        np.testing.assert_array_equal(ci.horizon.dcm, p["horizon_dcm"])
        np.testing.assert_array_equal(ci.horizon.phase, p["horizon_phase"])
    with pytest.raises(ValueError, match="problem.dcm_error"):
        _core.ControllerInput.from_dict({**problems[0], "dcm_error": [1.0, 2.0, 3.0]})


def test_every_input_key_is_an_attribute_of_the_bound_class(recording):
    """A field of the problem dict (the C++ ControllerInput) that the bound class lacks is invisible
    to users of the class and its stub."""
    problems, _, _ = recording
    ci = _core.ControllerInput.from_dict(problems[0])
    fields = [k for k in ci.to_dict() if not k.startswith("horizon_")]
    assert [k for k in fields if not hasattr(ci, k)] == []
    for k in fields:
        np.testing.assert_array_equal(np.asarray(getattr(ci, k)), np.asarray(ci.to_dict()[k]), err_msg=k)


def test_recorded_inputs_and_commands_match_the_dicts(recording):
    sc = resolve({"controller": {"type": "nmpc"}})
    core = sc.core_parameters()
    rec = _core.RecordingController(sc.build_controller(core), 100, 400)
    sim = _core.WalkingSimulation(core.robot, core.gait, core.pushes, core.settings, rec)
    sim.run()
    inputs, commands, problems, outputs = rec.inputs(), rec.commands(), rec.problems(), rec.outputs()
    assert len(inputs) == len(commands) == len(problems) == len(outputs) > 5
    for ci, co, p, o in zip(inputs, commands, problems, outputs):
        assert isinstance(ci, _core.ControllerInput) and isinstance(co, _core.ControllerOutput)
        assert ci.time == p["time"] and ci.phase == p["phase"]
        np.testing.assert_array_equal(ci.dcm_error, p["dcm_error"])
        np.testing.assert_array_equal(ci.horizon.foothold, p["horizon_foothold"])
        np.testing.assert_array_equal(co.zmp_offset, o["zmp_offset"])
        assert co.status.name == o["status"] and co.step_time_change == o["step_time_change"]
        assert co.to_dict()["status"] == o["status"]


def test_compute_on_a_bound_input_equals_solve_on_its_dict(recording):
    problems, _, _ = recording
    a, b = dcmpc.NMPC("flat-foot"), dcmpc.NMPC("flat-foot")
    for p in problems:
        ci = _core.ControllerInput.from_dict(p)
        out = a.controller.compute(ci)
        ref = b.controller.solve(p)
        np.testing.assert_array_equal(out.zmp_offset, ref["zmp_offset"])
        np.testing.assert_array_equal(out.hip_acceleration, ref["hip_acceleration"])
        np.testing.assert_array_equal(out.step_position_change, ref["step_position_change"])
        assert out.step_time_change == ref["step_time_change"] and out.status.name == ref["status"]
    # the Python wrapper takes the bound class too; validate_input explains a bad field the same way
    mpc = dcmpc.NMPC("flat-foot")
    ci = _core.ControllerInput.from_dict(problems[1])
    assert mpc.solve(ci).status in ("ok", "iteration_cap")
    ci.dcm_error[0] = float("nan")  # the vector fields are writable views
    assert mpc.controller.validate_input(ci) == "dcm_error.x: must be in [-100, 100] m, got nan"
    assert mpc.controller.compute(ci).status == _core.Status.invalid_input
    ci.dcm_error[0] = 0.0
    assert mpc.controller.validate_input(ci) == ""
    ci.horizon = None
    assert "horizon" in mpc.controller.validate_input(ci)
    with pytest.raises(TypeError, match="ControllerInput or a dict"):
        mpc.controller.validate_input([1, 2])


def test_reprs_name_the_values():
    ci = _core.ControllerInput()
    ci.time, ci.dcm_error = 1.5, np.array([0.01, -0.02])
    r = repr(ci)
    assert r.startswith("ControllerInput(time=1.5") and "dcm_error=[0.01, -0.02]" in r and "horizon=None" in r
    assert repr(_core.ControllerOutput()).startswith("ControllerOutput(status=ok")
    h = _core.HorizonReference(0.025, np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(3, dtype=np.int32), np.zeros(3),
                               np.full(3, 0.7))
    assert repr(h) == "HorizonReference(length=3, stage_time=0.025)"
    with pytest.raises(ValueError, match="same number of stages"):
        _core.HorizonReference(0.025, np.zeros((3, 2)), np.zeros((2, 2)), np.zeros(3, dtype=np.int32), np.zeros(3),
                               np.zeros(3))
    assert _core.ControllerInput.time_in_phase.__doc__ == "t_s, time since the phase began [s], [0, 20]"  # units


def test_walker_step_targets_equal_the_tick_row():
    core = resolve(None, {"controller.type": "ankle", "push.force": [0.0, 60.0]}).core_parameters()
    names = list(_core.Walker.target_names)
    w_row = _core.Walker(core.robot, core.gait, core.settings, _core.AnkleController(_core.AnkleParameters()))
    w_obj = _core.Walker(core.robot, core.gait, core.settings, _core.AnkleController(_core.AnkleParameters()))
    out = np.zeros(len(names))
    rng = np.random.default_rng(3)
    dcm = np.zeros(2)
    ticks = 0
    while True:
        alive = w_row.tick(dcm, np.zeros(2), np.zeros(2), out)
        t = w_obj.step(dcm, np.zeros(2), np.zeros(2))
        assert alive == (t is not None)
        if t is None:
            break
        same = np.arange(len(names)) != names.index("solve_time_us")  # wall-clock, differs between the walkers
        np.testing.assert_array_equal(t.row()[same], out[same])
        np.testing.assert_array_equal(w_obj.targets.row(), t.row())
        assert t.support == _core.Support(int(out[names.index("support")]))
        np.testing.assert_array_equal(t.cmp, out[[names.index("cmp_x"), names.index("cmp_y")]])
        assert t.command.status == _core.Status(int(out[names.index("status")]))
        dcm = t.dcm_ref + rng.normal(0.0, 0.002, 2)  # a noisy plant that follows the reference
        ticks += 1
    assert ticks > 1000 and "WalkerTargets(time=" in repr(w_obj.targets)


def _mypy(*args: str):
    cmd = [sys.executable, "-m", "mypy", "--no-incremental", "--cache-dir", os.devnull, *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)


@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy is not installed (pip install .[test])")
def test_mypy_accepts_the_examples_and_rejects_a_wrong_field(tmp_path):
    r = _mypy("examples/")
    assert r.returncode == 0, r.stdout + r.stderr
    bad = tmp_path / "bad.py"
    bad.write_text("from dcmpc import ControllerInput, _core\n"
                   "ci = ControllerInput()\n"
                   "ci.dcm_eror = 1.0\n"
                   "n: str = _core.Walker.target_names[0]\n"
                   "s: int = ci.time_in_phase\n")
    r = _mypy(str(bad))
    assert r.returncode != 0
    assert "dcm_eror" in r.stdout and "time_in_phase" not in r.stdout.split("bad.py:3")[0]
    assert 'bad.py:5: error: Incompatible types in assignment (expression has type "float"' in r.stdout, r.stdout


def test_bench_replays_bound_inputs_like_dicts(recording):
    problems, _, _ = recording
    inputs = [_core.ControllerInput.from_dict(p) for p in problems]
    a = _core.bench_controller(dcmpc.NMPC("flat-foot").controller, problems, 1, True)
    b = _core.bench_controller(dcmpc.NMPC("flat-foot").controller, inputs, 1, True)
    for k in ("sqp_iterations", "qp_iterations", "status"):
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
