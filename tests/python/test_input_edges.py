"""Input at the edges of floating point and of the file system: every case ends in a
one-line error naming the field and its range (exit 2 at the CLI) or in a correct result.

Classes: vectors normalised without over/underflow; integers too large for a float; values
inside the old ranges that are physically meaningless; files that are not regular, too large or too
deeply nested; echoed values of unbounded length; a UTF-8 BOM; CSV digit separators."""
import math
import os
import re

import pytest

import dcmpc
from dcmpc import ScenarioError, load_scenario
from dcmpc.fields import unit_vector
from dcmpc.input_limits import MAX_NESTING, MAX_TOML_BYTES, nesting_depth, shorten
from dcmpc.profile import read_profile

from conftest import run_cli

HUGE = 10**400  # an integer no float can hold
HUGE_TEXT = "1" * 400


def one_line_usage_error(proc, *needles):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    err = proc.stderr.strip()
    assert "\n" not in err and "Traceback" not in err and "internal error" not in err, err
    assert len(err) < 600, len(err)
    for n in needles:
        assert n in err, (n, err)
    return err


# ------------------------------------------------------------------------------ floating point
@pytest.mark.parametrize("v", [(1.7e308, 1.7e308), (5e-324, 5e-324), (-1e-310, 1e-310), (3.0, 4.0), (1e308, -1e-308)])
def test_unit_vector_scales_before_the_norm(v):
    u = unit_vector(v, "d")
    assert math.isclose(math.hypot(*u), 1.0, rel_tol=1e-15)
    assert math.isclose(math.atan2(u[1], u[0]), math.atan2(v[1], v[0]), abs_tol=1e-15)


@pytest.mark.parametrize("v", [(0.0, 0.0), (math.inf, 1.0), (math.nan, 0.0)])
def test_unit_vector_refuses_zero_and_non_finite(v):
    with pytest.raises(ScenarioError, match="d: must be a nonzero, finite vector"):
        unit_vector(v, "d")


def test_max_push_direction_at_the_float_limits_is_normalised(tmp_path):
    for d in (["1.7e308", "1.7e308"], ["5e-324", "5e-324"]):
        proc = run_cli("max-push", "--push-direction", *d, "--controller", "ankle", "--resolution", "100", "--cap", "300",
                       "--quiet", "--no-monotone-check")
        assert proc.returncode == 0, proc.stderr
        assert '"direction": [0.7071067811865475, 0.7071067811865475]' in proc.stdout
        # the impulse is the one applied along the unit direction: |F| x 51 ticks x 1 ms
        assert '"applied_impulse_Ns": 10.19' in proc.stdout


@pytest.mark.parametrize("source, key", [
    ({"push": {"force": [HUGE, 0]}}, "push.force"),
    ({"push": {"duration": HUGE}}, "push.duration"),
    ({"robot": {"mass": -HUGE}}, "robot.mass"),
    ({"gait": {"number_of_steps": HUGE}}, "gait.number_of_steps"),
    ({"faults": {"seed": HUGE}}, "faults.seed"),
])
def test_integers_too_large_for_a_float_are_range_errors(source, key):
    with pytest.raises(ScenarioError) as info:
        load_scenario(source)
    assert info.value.key == key and len(str(info.value)) < 300, str(info.value)


def test_huge_integers_in_toml_and_cli_flags_are_clean_errors(tmp_path):
    toml = tmp_path / "big.toml"
    toml.write_text(f"[push]\nforce = [{HUGE_TEXT}, 0]\n")
    one_line_usage_error(run_cli("simulate", toml, "--out", tmp_path / "o"), "push.force")
    one_line_usage_error(run_cli("simulate", "--push-force", HUGE_TEXT, "0", "--out", tmp_path / "o"),
                         "push.force", "--push-force")
    one_line_usage_error(run_cli("max-push", "--cap", HUGE_TEXT, "--quiet"), "max_push.cap", "1.111e399")
    one_line_usage_error(run_cli("max-push", "--jobs", HUGE_TEXT, "--quiet"), "max_push.jobs")
    one_line_usage_error(run_cli("max-push", "--resolution", "5e-324", "--quiet"), "max_push.resolution",
                         "[0.01, 1000] N")
    toml.write_text("[push]\nforce = [" + "9" * 5000 + ", 0]\n")  # beyond int()'s 4300 digits
    one_line_usage_error(run_cli("simulate", toml, "--out", tmp_path / "o"), "invalid TOML")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("tables, key, expected", [
    ({"robot": {"mass": 5e-324}}, "robot.mass", "[0.1, 1000] kg"),
    ({"robot": {"gravity": 1e-300}}, "robot.gravity", "[0.1, 100] m/s^2"),
    ({"robot": {"foot_length": 1e-300}}, "robot.foot_length", "0 (point foot) or in [0.001, 1] m"),
    ({"robot": {"pelvis_width": 1e-300}}, "robot.pelvis_width", "[0.01, 2] m"),
    ({"robot": {"inertia_pitch": 1000.0, "mass": 1.0}}, "robot.inertia_pitch", "[0, 1] m s^2/rad"),
    ({"gait": {"step_width": 1e-300}}, "gait.step_width", "[0.01, 1] m"),
    ({"simulation": {"preview_jerk_weight": 5e-324}}, "simulation.preview_jerk_weight", "[1e-08, 1e6]"),
    ({"controller": {"type": "nmpc", "weights": {"hip": [5e-324, 1.0]}}}, "controller.weights.hip", "[1e-08, 1e8]"),
    ({"controller": {"type": "nmpc", "limits": {"zmp_offset_max": [1e-300, 0.05]}}}, "controller.limits.zmp_offset_max",
     "each 0 or of magnitude >= 1e-06"),
    ({"controller": {"type": "nmpc", "limits": {"step_time_change_min": -1e-300}}},
     "controller.limits.step_time_change_min", "0 (no shorter steps) or in [-5, -0.0001] s"),
    ({"controller": {"type": "nmpc", "sqp_tolerance": 1e-300}}, "controller.sqp_tolerance", "[1e-12, 10]"),
])
def test_physically_meaningless_values_are_refused_with_their_unit(tables, key, expected):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tables)
    assert info.value.key == key and expected in str(info.value), str(info.value)


def test_the_hip_lever_check_names_no_controller():
    for ctrl in ("ankle", "nmpc", "baseline"):
        with pytest.raises(ScenarioError, match=r"robot.inertia_roll: inertia_roll / \(mass gravity\)") as info:
            load_scenario({"robot": {"inertia_roll": 500.0, "mass": 10.0}, "controller": {"type": ctrl}})
        assert "nmpc" not in str(info.value)


def test_tiny_mass_at_the_cli_is_an_error_not_a_nan_walk(tmp_path):
    (tmp_path / "m.toml").write_text("[robot]\nmass = 5e-324\n")
    one_line_usage_error(run_cli("simulate", tmp_path / "m.toml", "--out", tmp_path / "o"), "robot.mass", "kg")


# ------------------------------------------------------------------------------ size and depth
def test_non_regular_files_are_refused_at_once(tmp_path):
    for path in ("/dev/zero", "/dev/null"):
        one_line_usage_error(run_cli("simulate", path, "--out", tmp_path / "o", timeout=30), "not a regular file")
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # opening a FIFO for reading would block without O_NONBLOCK
    one_line_usage_error(run_cli("simulate", fifo, "--out", tmp_path / "o", timeout=30), "not a regular file")
    with pytest.raises(ScenarioError, match="push.profile: is not a regular file"):
        read_profile("/dev/zero")
    one_line_usage_error(run_cli("simulate", "--push-profile", "/dev/zero", "--out", tmp_path / "o", timeout=30),
                         "push.profile", "not a regular file")


def test_oversized_files_are_refused_before_parsing(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text("[push]\nforce = [" + ",".join(["1.0"] * (MAX_TOML_BYTES // 4)) + "]\n")
    one_line_usage_error(run_cli("simulate", big, "--out", tmp_path / "o", timeout=60), "a TOML file may be at most 1 MiB")
    csv = tmp_path / "big.csv"
    with open(csv, "w") as f:
        f.write("time,fx,fy\n")
        f.write("0,0,0\n" * (3 << 20))  # 18 MiB
    with pytest.raises(ScenarioError, match="a CSV file may be at most 16 MiB"):
        read_profile(str(csv))


def test_csv_row_limits_count_the_rows_below_the_header(tmp_path):
    from dcmpc.footsteps import read_steps_csv
    from dcmpc.input_limits import MAX_CSV_ROWS
    from dcmpc.schema import MAX_PLAN_STEPS

    profile = tmp_path / "rows.csv"
    profile.write_text("time,fx,fy\n" + "".join(f"{i * 1e-4:.4f},1,0\n" for i in range(MAX_CSV_ROWS + 1)))
    with pytest.raises(ScenarioError, match=f"{MAX_CSV_ROWS + 1} data rows below the header; a force profile may "
                                            f"have at most {MAX_CSV_ROWS} rows"):
        read_profile(str(profile))
    steps = tmp_path / "steps.csv"
    steps.write_text("foot,x,y,yaw,duration\n" + "".join(
        f"{'left' if i % 2 == 0 else 'right'},0,{0.11 if i % 2 == 0 else -0.11},0,0.7\n" for i in range(MAX_PLAN_STEPS + 1)))
    with pytest.raises(ScenarioError, match=f"{MAX_PLAN_STEPS + 1} steps below the header; a footstep plan may have "
                                            f"at most {MAX_PLAN_STEPS} steps"):
        read_steps_csv(str(steps), 0.7)


def test_deep_nesting_is_refused_naming_the_file(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("[robot]\nx = " + "[" * 500 + "]" * 500 + "\n")
    err = one_line_usage_error(run_cli("simulate", deep, "--out", tmp_path / "o"), "deep.toml", "nested more than 16")
    assert "RecursionError" not in err
    deep.write_text("[gait]\norigin = " + "[" * 20 + "]" * 20 + "\n")  # parses, then the depth check
    with pytest.raises(ScenarioError, match="nested more than 16"):
        load_scenario(str(deep))
    nested = {}
    for _ in range(2000):  # a dict deeper than Python's recursion limit
        nested = {"a": nested}
    with pytest.raises(ScenarioError, match="scenario: nested more than 16"):
        load_scenario({"robot": nested})
    assert nesting_depth({"a": [[1]]}) == 3 and nesting_depth([[[[]]]], limit=2) == 3 and MAX_NESTING == 16


def test_long_values_are_echoed_shortened():
    long_path = "a" * 50_000_000
    for source in (long_path, {"push": {"profile": "b" * 50_000_000}}):
        with pytest.raises(ScenarioError) as info:
            dcmpc.simulate(source)
        assert len(str(info.value)) < 400 and re.search(r"\(5000\d{4} characters\)", str(info.value))
    with pytest.raises(ScenarioError) as info:
        load_scenario({"gait": {"first_swing": "x" * 10**6}})
    assert len(str(info.value)) < 300
    with pytest.raises(ScenarioError) as info:
        load_scenario({"push": {"force": list(range(10**6))}})
    assert len(str(info.value)) < 300
    assert shorten("abc") == "abc" and len(shorten("x" * 1000)) < 210


def test_a_utf8_bom_is_allowed_and_csv_digit_separators_are_not(tmp_path):
    toml = tmp_path / "bom.toml"
    toml.write_bytes(b"\xef\xbb\xbf[push]\nforce = [100.0, 0.0]\n")
    assert load_scenario(str(toml)).push["force"] == (100.0, 0.0)
    assert run_cli("simulate", toml, "--no-figure", "--out", tmp_path / "o").returncode == 0
    csv = tmp_path / "u.csv"
    csv.write_text("time,fx,fy\n0,1_000,0\n0.1,0,0\n")
    with pytest.raises(ScenarioError, match=r"row 2: fx must be a number, got '1_000'"):
        read_profile(str(csv))
    csv.write_text("\ufefftime,fx,fy\n0,1e3,0\n0.1,-.5,0\n")
    assert read_profile(str(csv)).fx == (1000.0, -0.5)
