"""`dcmpc bench` and the heap-allocation counter (never asserts times)."""
import json
import os
import subprocess
import sys
import textwrap

import pytest

from dcmpc.experiments import bench

FIELDS = ("median_us", "p90_us", "p99_us", "max_us", "allocations_per_solve", "horizon", "sqp_iterations_max")
linux_counter = pytest.mark.skipif(not sys.platform.startswith("linux") or bench.counter_library() is None,
                                   reason="the LD_PRELOAD allocation counter is Linux-only and must be installed")


def _run(*argv, env=None):
    return subprocess.run([sys.executable, "-m", "dcmpc", *argv], capture_output=True, text=True, timeout=120,
                          env=env)


@pytest.fixture(scope="module")
def bench_json():
    env = {k: v for k, v in os.environ.items() if k != bench.PRELOAD_FLAG}
    proc = _run("bench", "--horizon", "10", "--json", "--repeats", "1", "--every", "40", env=env)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_bench_json_fields(bench_json):
    row = bench_json
    assert isinstance(row, dict)  # one horizon -> one object
    for key in FIELDS:
        assert key in row, key
    assert row["horizon"] == 10
    assert row["problems"] >= 100 and row["walk"]["calls_per_walk"] > 1000
    assert 1 <= row["sqp_iterations_max"] <= 3  # the robot's SQP cap
    assert row["median_us"] <= row["p90_us"] <= row["p99_us"] <= row["max_us"]
    assert row["machine"]["cpus"] == os.cpu_count()


def test_bench_reports_the_feedback_phase_apart(bench_json):
    # the NMPC is replayed as prepare() + feedback(): the feedback phase's median and p99 are
    # reported apart (values are reported, never asserted against a time)
    fb = bench_json["feedback"]
    for key in ("median_us", "p99_us", "prepare_median_us", "median_ratio_to_full_call"):
        assert key in fb, key
    assert 0.0 < fb["median_us"] <= fb["p99_us"]
    assert fb["median_ratio_to_full_call"] > 0.0


def test_bench_predictive_prepare_flag_times_that_mode_without_allocating():
    env = {k: v for k, v in os.environ.items() if k != bench.PRELOAD_FLAG}
    proc = _run("bench", "--horizon", "5", "--json", "--repeats", "1", "--every", "80", "--no-walk",
                "--predictive-prepare", env=env)
    assert proc.returncode == 0, proc.stderr
    row = json.loads(proc.stdout)
    assert row["predictive_prepare"] is True and "feedback" in row
    assert row["sqp_iterations_max"] <= 6  # both phases' SQP iterations, each at most the cap of 3
    if row["allocations_per_solve"] is not None:
        assert row["allocations_per_solve"] == 0


def test_bench_ceiling_set_is_a_different_set_of_pushed_walks():
    # the second replay set (pushes near the ceiling): reported with its name, not the reference set
    env = {k: v for k, v in os.environ.items() if k != bench.PRELOAD_FLAG}
    proc = _run("bench", "--horizon", "5", "--json", "--repeats", "1", "--every", "80", "--no-walk",
                "--replay-set", "ceiling", env=env)
    assert proc.returncode == 0, proc.stderr
    row = json.loads(proc.stdout)
    assert row["replay_set"] == "ceiling" and "near the ceiling" in row["source"]
    assert row["problems"] > 10
    assert bench.CEILING_WALKS != bench.RECORDED_WALKS
    with pytest.raises(ValueError, match="replay_set"):
        bench.record_set(5, replay_set="hardest")


@linux_counter
def test_bench_reports_zero_allocations_for_riccati(bench_json):
    # dcmpc bench re-executed itself with the counter preloaded, so the count is real
    assert bench_json["allocations_per_solve"] == 0, bench_json.get("allocations_reason")
    assert bench_json["calls_that_allocated"] == 0


def test_bench_without_counter_says_why():
    env = dict(os.environ, **{bench.PRELOAD_FLAG: "1"})  # pretend we are the re-executed child
    env.pop("LD_PRELOAD", None)
    proc = _run("bench", "--horizon", "5", "--json", "--repeats", "1", "--every", "80", "--no-walk", env=env)
    assert proc.returncode == 0, proc.stderr
    row = json.loads(proc.stdout)
    assert row["allocations_per_solve"] is None and row["allocations_reason"]


@linux_counter
def test_allocation_counter_counts_and_riccati_nmpc_is_allocation_free():
    code = textwrap.dedent("""
        import json
        import numpy as np
        from dcmpc import _core, record_problems
        assert _core.allocation_count() >= 0, "counter not preloaded"
        p = _core.NmpcParameters()
        c0 = _core.allocation_count()
        riccati = _core.NmpcController(p)  # construction allocates all storage
        construction = _core.allocation_count() - c0
        problems = record_problems({"controller": {"type": "nmpc"}, "push": {"force": [300.0, 0.0]}},
                                   every=40).problems
        r = _core.bench_controller(riccati, problems, 2)
        print(json.dumps({"construction": construction, "measured": bool(r["allocations_measured"]),
                          "riccati_max": int(np.max(r["allocations"])), "calls": int(r["allocations"].size)}))
    """)
    env = dict(os.environ, LD_PRELOAD=bench.counter_library())
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["construction"] > 0  # the counter sees real allocations
    assert out["measured"] and out["calls"] > 100
    assert out["riccati_max"] == 0  # the real-time path does not allocate


def test_bench_rejects_bad_horizon():
    proc = _run("bench", "--horizon", "0")
    assert proc.returncode == 2 and "--horizon" in proc.stderr


@pytest.mark.parametrize("argv, key", [
    (["--repeats", "9" * 400], "bench.repeats: must be an integer in [1, 1000]"),  # a 400-digit integer
    (["--repeats", "0"], "bench.repeats: must be an integer in [1, 1000]"),
    (["--every", "nan"], "bench.every: must be an integer in [1, 100000]"),
    (["--horizon", "10", "65"], "bench.horizon[1]: must be an integer in [1, 64]"),
    (["--horizon", "10.5"], "bench.horizon[0]: must be an integer in [1, 64]"),
])
def test_bench_flags_out_of_range_are_one_line_usage_errors(argv, key):
    proc = _run("bench", *argv)
    assert proc.returncode == 2, proc.stderr
    assert key in proc.stderr and "(from --" in proc.stderr
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
