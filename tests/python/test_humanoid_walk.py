"""A short headless G1 walk (2 steps, NMPC, unpushed) through the whole-body torque QP
(dcmpc.fullbody.humanoid_walk), and the CLI's --robot checks. Skipped without mujoco, pin or
example-robot-data."""
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="mujoco not installed (pip install '.[fullbody]')")
pytest.importorskip("pinocchio", reason="pin not installed (pip install '.[fullbody]')")
pytest.importorskip("proxsuite", reason="proxsuite not installed (pip install '.[fullbody]')")
try:
    from dcmpc.fullbody.humanoids import robots_folder

    robots_folder()
except ImportError:
    pytest.skip("example-robot-data not installed (pip install '.[fullbody]')", allow_module_level=True)

from dcmpc.fullbody.humanoid_walk import walk_humanoid  # noqa: E402

from conftest import run_cli  # noqa: E402


def test_short_g1_walk_with_the_nmpc():
    r = walk_humanoid("g1", None, {"controller.type": "nmpc", "gait.number_of_steps": 2, "push.force": [0.0, 0.0]})
    s = r.summary()
    assert s["finished"] and not s["fell"], s["fall_reason"]
    assert s["touchdowns"] >= 3  # half step, 2 steps (and the final one)
    assert s["foothold_error_rms_m"] < 0.02
    assert s["qp_failures"] < 0.01 * s["ticks"]
    assert s["zmp_error_single_support_rms_m"] is not None and s["real_time_factor"] > 0
    assert np.all(np.isfinite(r["com_z"])) and np.all(np.abs(r["com_z"] - r["com_z"][0]) < 0.05)


def test_cli_robot_flag_errors():
    out = run_cli("fullbody", "simulate", "--robot", "g1", "--video", "--out", "/nonexistent/x")
    assert out.returncode == 2
    out = run_cli("fullbody", "simulate", "--robot", "asimo")
    assert out.returncode == 2 and "--robot" in out.stderr
