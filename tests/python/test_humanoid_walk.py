"""Short headless G1 and Talos walks (2 steps, NMPC; a 100 N lateral push on G1) through the whole-body torque QP
(dcmpc.fullbody.humanoid_walk), the CLI's --robot checks and [fullbody] robot; the default 8-step walks are
marked slow (--run-slow). Skipped without mujoco, pin or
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
    assert s["zmp_error_single_support_rms_m"] is not None and s["real_time_factor"] > 0 and s["real_time_factor_cpu"] > 0
    assert np.all(np.isfinite(r["com_z"])) and np.all(np.abs(r["com_z"] - r["com_z"][0]) < 0.05)
    # the pelvis task holds the root link's yaw: with roll/pitch only (WalkGains(pelvis_yaw=False)) it
    # swung to 0.70 rad in this walk (measured), with it 0.06 rad
    assert np.max(np.abs(r["pelvis_yaw"])) < 0.1
    # the same walk twice in one process: bit for bit (test_pushed_walk_repeats_bit_for_bit_in_one_process)


def _heap_noise(seed):
    """Allocations of seeded random sizes kept alive: the next walk's arrays land at other addresses."""
    rng = np.random.default_rng(seed)
    return [np.zeros(int(n)) for n in rng.integers(1, 5000, 40)] + [bytearray(int(n)) for n in rng.integers(1, 300, 40)]


@pytest.mark.parametrize("robot", ["g1", "gazelle-like"])
def test_pushed_walk_repeats_bit_for_bit_in_one_process(robot):
    # The same pushed walk twice in one process, the heap disturbed in between, gives the same log bit for
    # bit (every channel but the wall-time ones) and the same length. What broke this before: numpy's
    # threaded BLAS (now one thread during a walk) and the ProxQP torque QP, whose solutions of the same
    # problem differ by ~4e-16 with the heap state (measured: 12 identical dense QPs, 59 unknowns, built
    # after random allocations, 4 of them differed), which the pushed walk amplifies to millimetres (its
    # G1 walks left each other from the settling on); DAQP, the default, gives the same bits.
    from dcmpc.fullbody.simulate import simulate_fullbody

    push = {"controller.type": "nmpc", "gait.number_of_steps": 2, "push.step": 2, "push.time": 0.0,
            "push.duration": 0.05, "push.force": [0.0, 60.0] if robot == "g1" else [150.0, 0.0]}

    def walk():
        return walk_humanoid(robot, None, push) if robot == "g1" else simulate_fullbody(None, push, robot=robot)

    a = walk()
    noise = _heap_noise(1)
    b = walk()
    assert a.summary()["recovered"] and b.summary()["recovered"]
    timing = {"solve_time_us", "qp_time_us", "mj_step_time_us"}
    keep = [i for i, n in enumerate(a.channels) if n not in timing]
    assert a.channels == b.channels and a.log.shape == b.log.shape and len(noise) == 80
    assert np.array_equal(a.log[:, keep], b.log[:, keep], equal_nan=True)


def test_cli_robot_flag_errors(tmp_path):
    # --video and --debris work for the humanoids now (test_humanoid_debris_video.py): a bad value is
    # refused before the walk, and nothing is written
    out = run_cli("fullbody", "simulate", "--robot", "g1", "--video", "--debris-height", "0.5",
                  "--out", tmp_path / "x")
    assert out.returncode == 2 and "fullbody.debris_height" in out.stderr and not (tmp_path / "x").exists()
    out = run_cli("fullbody", "simulate", "--robot", "asimo")
    assert out.returncode == 2 and "--robot" in out.stderr


def test_scenario_fullbody_robot_selects_the_body_and_both_bodies_share_the_summary(tmp_path):
    import json

    from dcmpc.fullbody.simulate import simulate_fullbody

    scen = tmp_path / "g1.toml"
    scen.write_text('[fullbody]\nrobot = "g1"\n[gait]\nnumber_of_steps = 2\n[controller]\ntype = "nmpc"\n'
                    '[push]\nforce = [0.0, 0.0]\n', encoding="utf-8")
    out = run_cli("fullbody", "simulate", str(scen), "--no-figure", "--out", str(tmp_path / "g1"), timeout=600)
    assert out.returncode == 0, out.stderr
    g1 = json.loads((tmp_path / "g1" / "summary.json").read_text(encoding="utf-8"))
    g1 = g1.get("summary", g1)
    assert g1["model"] == "g1" and g1["plant"] == "mujoco whole body (torque QP)" and g1["finished"]
    # the flag wins over the scenario: --robot gazelle-like walks the paper's robot
    gz = simulate_fullbody(str(scen), robot="gazelle-like").core_summary
    assert gz["model"] == "gazelle_like.xml"
    common = {"finished", "fell", "push_complete", "came_to_rest", "recovered", "max_dcm_error_m", "fall_reason",
              "applied_impulse_Ns", "phase_start_times_s", "status_counts", "plant", "model"}
    assert common <= set(g1) and common <= set(gz)
    assert {"qp_failures", "real_time_factor", "real_time_factor_cpu"} <= set(g1) - set(gz)
    assert {"foothold_error_rms_m", "foothold_yaw_error_max_rad"} <= set(g1) & set(gz)
    assert {"debris_count", "debris_seed"} <= set(gz) & set(g1)  # both bodies walk on debris
    assert g1["debris_count"] == 0 and g1["max_foot_force_N"] > 0


def test_g1_recovers_a_lateral_push_with_the_minimum_foot_distance():
    # a 4-step walk, 80 N toward -y for 0.05 s at the start of the 2nd step, while the left foot
    # swings toward the stance foot. Measured before the pelvis yaw task and the joint-limit rows (DAQP,
    # pelvis task): 60, 70, 80, 90 N recovered, 100 N fell (with ProxQP 100 N recovered, 120 N fell); now 80 N
    # recovered (this test), the search in docs/fullbody.md. The bound is active: the last
    # step lands at the minimum distance (0.09 m), 0.072 m from the stance foot without it.
    r = walk_humanoid("g1", None, {"controller.type": "nmpc", "gait.number_of_steps": 4, "push.force": [0.0, -80.0],
                                   "push.step": 2, "push.time": 0.0, "push.duration": 0.05})
    s = r.summary()
    assert s["recovered"], s["fall_reason"]
    f = r.footholds
    d = r.scenario.robot["min_foot_distance"]
    assert d > 0.05
    assert all(abs(f[k + 1][1] - f[k][1]) >= d - 1e-9 for k in range(1, len(f) - 1))


def test_short_talos_walk_with_the_nmpc():
    r = walk_humanoid("talos", None, {"controller.type": "nmpc", "gait.number_of_steps": 2, "push.force": [0.0, 0.0]})
    s = r.summary()
    assert s["finished"] and not s["fell"], s["fall_reason"]
    assert s["foothold_error_rms_m"] < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_default_walk_lands_within_1_cm(robot):
    # the criterion: the default straight walk of the nominal gait (8 steps), unpushed,
    # foothold error at touchdown <= 1 cm RMS (16 s G1, 23 s Talos here; more on a loaded machine)
    r = walk_humanoid(robot, None, {"controller.type": "nmpc", "push.force": [0.0, 0.0]})
    s = r.summary()
    assert s["finished"] and not s["fell"], s["fall_reason"]
    assert s["touchdowns"] >= 9 and s["foothold_error_rms_m"] <= 0.01


def test_g1_walks_a_turning_plan():
    import math

    from dcmpc import footsteps

    # 4 steps turning 15 degrees each (G1's nominal step length 0.1 m, width its pelvis width), then a
    # straight step and the closing one
    steps = footsteps.turn_steps(math.radians(60), 0.38, straight_before=1, straight_after=1, step_length=0.1,
                                 step_width=0.23701291)
    assert np.sum(np.abs(np.diff([0.0] + [st["yaw"] for st in steps]) - math.radians(15)) < 1e-9) == 4
    r = walk_humanoid("g1", {"gait": {"steps": steps}}, {"controller.type": "nmpc", "push.force": [0.0, 0.0]})
    s = r.summary()
    assert s["finished"] and not s["fell"], s["fall_reason"]
    assert s["touchdowns"] == len(steps)
    # every touchdown's sole heading within 0.02 rad of the plan (measured max 0.0031 rad, RMS 0.0013),
    # the sole centre within 5 mm RMS of the walker's target (measured 0.65 mm)
    assert s["foothold_yaw_error_max_rad"] < 0.02, s
    assert s["foothold_error_rms_m"] < 0.005, s
    final = steps[-1]["yaw"]
    for ch in ("torso_yaw", "left_sole_yaw", "right_sole_yaw"):  # the torso turned with the feet
        assert abs(r[ch][-1] - final) < 0.02, (ch, r[ch][-1])
    assert s["qp_failures"] < 0.01 * s["ticks"]


def test_wholebody_rtf_benchmark_writes_its_fields(tmp_path):
    # the benchmark's smoke run (1 short walk): it reports numbers and asserts nothing, so this only
    # checks that it runs and writes what docs/fullbody.md reads from it
    import json
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "wholebody_rtf.py"
    out = tmp_path / "rtf.json"
    run = subprocess.run([sys.executable, str(script), str(out), "--robots", "g1", "--repeats", "1", "--steps", "2"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    g1 = json.loads(out.read_text(encoding="utf-8"))["robots"]["g1"]
    for key in ("real_time_factor", "real_time_factor_cpu", "mj_step_real_time_factor", "loop_to_mj_step_cost",
                "qp_to_mj_step_cost"):
        assert g1[key]["min"] <= g1[key]["median"] <= g1[key]["max"] and g1[key]["median"] > 0
    assert g1["physics"][0]["finished"] and g1["physics"][0]["qp_failures"] == 0
