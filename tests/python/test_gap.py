"""The gap tool: the ceiling's per-tick plan agrees with the ceiling's closed form; the tool's files."""
import csv
import json

import numpy as np
import pytest

from conftest import run_cli
from dcmpc import ScenarioError
from dcmpc.experiments import ceiling
from dcmpc.experiments.ceiling_plan import plan
from dcmpc.experiments.gap import gap, write

NMPC = {"controller": {"type": "nmpc"}}
QUICK = {"time_grid": 0.1, "timing_steps": 2}  # a cheap timing search: the plan is checked, not the optimum


@pytest.fixture(scope="module")
def side_point():
    kw = dict(direction=(0.0, 1.0), step=2, time_s=0.3, duration=0.05, **QUICK)
    c = ceiling.ceiling_max_push(NMPC, **kw)
    st = ceiling.setup(NMPC, **kw)
    ticks = [int(round(d / st.prob.tick)) for d in c["optimal"]["step_durations_s"]] + [st.nominal[-1]]
    return c, st, ticks


def test_the_plan_at_the_ceiling_uses_every_strategy_to_its_limit_and_ends_in_the_region(side_point):
    c, st, ticks = side_point
    p = plan(st, ticks, c["max_force_N"])
    # the plan's torso LP is the exact per-tick model (no relaxation): its maximum is at most the ceiling's
    assert c["max_force_N"] - 1.0 < p["max_force_N"] <= c["max_force_N"] + 1e-9
    assert p["force_N"] == pytest.approx(p["max_force_N"])
    assert p["alpha"][1] == pytest.approx(1.0, abs=1e-9)  # +y binds: every y input at its upper end
    assert np.allclose(p["step_change"][:, 1], [hi for _, hi in c["optimal"]["step_position_change_range_m"][1]])
    for a in range(2):
        # the tick-by-tick DCM ends where the closed form puts it: |xi_end - c| = |2 alpha - 1| (region)
        assert p["final_dcm_error_m"][a] == pytest.approx(abs(2 * p["alpha"][a] - 1) * p["final_region_m"][a],
                                                          abs=1e-6)
        assert p["final_dcm_error_m"][a] <= p["final_region_m"][a] + 1e-9
    assert np.all(np.abs(p["zmp_offset"][:-st.nominal[-1], 1]) <= st.prob.axes[1].zb + 1e-12)
    assert np.all(np.abs(p["torso_accel"]) <= max(ax.accel_max for ax in st.prob.axes) + 1e-9)


def test_a_smaller_force_uses_less_of_every_range_and_still_recovers(side_point):
    c, st, ticks = side_point
    p = plan(st, ticks, 0.8 * c["max_force_N"])
    assert 0.0 < p["alpha"][1] < 1.0
    assert p["final_dcm_error_m"][1] <= p["final_region_m"][1]
    # above the ceiling the plan is clipped to its maximum
    assert plan(st, ticks, 2.0 * c["max_force_N"])["force_N"] == pytest.approx(p["max_force_N"])


def test_gap_writes_the_series_and_the_figure(tmp_path):
    out = gap(NMPC, direction=(1.0, 0.0), step=2, time_s=0.4, force=400.0, search_max=False, **QUICK)
    s = out["summary"]
    assert s["walk_recovered"] and s["controller_max_force_N"] is None
    absorbed = s["absorbed_m"]
    for who in ("controller", "ceiling_plan", "ceiling_at_max"):
        assert set(absorbed[who]) >= {"ankle", "hip", "step_position", "step_timing", "total", "by_window"}
        assert all(np.isfinite(absorbed[who][k]) for k in ("ankle", "hip", "step_position", "step_timing"))
    # what the strategies took out adds up to what the push put in (a recovered walk ends at rest; the plan's
    # end offset is inside the region, discounted by e^{-w T})
    assert absorbed["controller"]["total"] == pytest.approx(s["push_m"], rel=0.02)
    assert absorbed["ceiling_plan"]["total"] == pytest.approx(s["push_m"], rel=0.02)
    # the plan at the ceiling absorbs more than the plan at 400 N (the push is larger)
    assert absorbed["ceiling_at_max"]["total"] > absorbed["ceiling_plan"]["total"]
    paths = write(out, str(tmp_path / "gap"))
    assert json.load(open(paths["gap"]))["force_N"] == 400.0
    series = json.load(open(paths["series_json"]))
    assert len(series["ceiling_cmp_x"]) == len(series["ceiling_t_s"])
    rows = list(csv.reader(open(paths["series_csv"])))
    assert rows[0][0] == "source" and "cmp_x" in rows[0]
    assert (tmp_path / "gap" / "gap.png").stat().st_size > 10_000
    # written as one set: a rerun without the figure removes the old gap.png, and no staging folder is left
    again = write(out, str(tmp_path / "gap"), figure=False)
    assert "figure" not in again and sorted(p.name for p in (tmp_path / "gap").iterdir()) == \
        ["gap.json", "series.csv", "series.json"]


def test_a_failed_gap_write_keeps_the_previous_files(tmp_path, monkeypatch):
    from dcmpc import atomic

    folder = tmp_path / "gap"
    folder.mkdir()
    (folder / "gap.json").write_text('{"old": true}')
    (folder / "series.csv").write_text("old")
    out = {"summary": {"force_N": 1.0}, "series": {"controller_t_s": np.zeros(2), "ceiling_t_s": np.zeros(2)}}
    real = atomic.write_json

    def full_disk_on_series(path, data):
        if path.endswith("series.json"):
            raise OSError(28, "No space left on device")
        real(path, data)

    monkeypatch.setattr(atomic, "write_json", full_disk_on_series)
    with pytest.raises(OSError):
        write(out, str(folder), figure=False)
    assert (folder / "gap.json").read_text() == '{"old": true}' and (folder / "series.csv").read_text() == "old"
    assert sorted(p.name for p in folder.iterdir()) == ["gap.json", "series.csv"]


@pytest.mark.parametrize("argv, expected", [
    (["gap", "--out", ""], "--out: must be a folder path, got ''"),
    (["gap", "--out", "FILE/x"], "--out: cannot write results to FILE/x: not a folder"),
    (["max-push", "--out", "."], "--out: cannot write .: it is a folder; give a file path"),
    (["max-push", "--out", "FILE/x.json"], "is not a folder"),
    (["max-push", "--out", ""], "--out: must be a file path, got ''"),
    (["bench", "--out", "FILE/x.json"], "is not a folder"),
])
def test_an_unusable_out_is_refused_before_any_work(tmp_path, monkeypatch, capsys, argv, expected):
    from dcmpc import cli
    from dcmpc.cli import max_push as max_push_cli
    from dcmpc.experiments import bench, gap as gap_mod

    def no_work(*a, **k):
        raise AssertionError("the work started before --out was checked")

    monkeypatch.setattr(gap_mod, "gap", no_work)
    monkeypatch.setattr(max_push_cli, "search", no_work)
    monkeypatch.setattr(bench, "reexec_with_counter", no_work)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "FILE").write_text("a file")
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and "\n" not in err and "Traceback" not in err, err


def test_bad_force_names_the_key_and_the_flag():
    with pytest.raises(ScenarioError, match="gap.force"):
        gap(NMPC, force=-1.0)
    with pytest.raises(ScenarioError, match="gap.force"):
        gap(NMPC, search_max=False, **QUICK)
    proc = run_cli("gap", "--force", "-5", "--out", "unused")
    assert proc.returncode == 2 and "--force" in proc.stderr and proc.stderr.count("\n") == 1


def test_the_reaction_delay_bound_in_gap_json_and_its_flag():
    out = gap(NMPC, direction=(0.0, 1.0), step=2, time_s=0.5, force=500.0, search_max=False, reaction_delay=0.005,
              **QUICK)
    cb = out["summary"]["causal_bound"]
    assert cb["reaction_delay_s"] == pytest.approx(0.005)
    assert 0.0 < cb["upper_bound_N"] < cb["clairvoyant_upper_bound_N"]
    assert cb["share_with_resolution"] is None and cb["equivalent_reaction_delay_s"] is None  # no max push
    with pytest.raises(ScenarioError, match="ceiling.reaction_delay"):
        gap(NMPC, force=500.0, search_max=False, reaction_delay=0.7)
    proc = run_cli("gap", "--reaction-delay", "-0.01", "--out", "unused")
    assert proc.returncode == 2 and "--reaction-delay" in proc.stderr and proc.stderr.count("\n") == 1
