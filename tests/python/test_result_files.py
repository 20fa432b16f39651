"""Result.save: log.npz, summary.json, figure.png, written atomically."""
import json
import os

import numpy as np
import pytest

from dcmpc import simulate


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    result = simulate({"push": {"force": [0.0, 120.0], "step": 3, "time": 0.2}})
    out = tmp_path_factory.mktemp("run")
    return result, result.save(str(out)), out


def test_files_exist_and_no_temporaries_are_left(saved):
    _, paths, out = saved
    assert sorted(os.listdir(out)) == ["figure.png", "log.npz", "summary.json"]
    assert set(paths) == {"log", "summary", "figure"}
    with open(paths["figure"], "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_files_get_the_usual_permissions(saved):
    _, paths, _ = saved
    mask = os.umask(0)
    os.umask(mask)
    for path in paths.values():
        assert os.stat(path).st_mode & 0o777 == 0o666 & ~mask


def test_log_npz_has_every_channel_and_the_footholds(saved):
    result, paths, _ = saved
    with np.load(paths["log"]) as npz:
        for name in result.channels:
            np.testing.assert_array_equal(npz[name], result[name])
        np.testing.assert_array_equal(npz["footholds"], result.footholds)
        np.testing.assert_array_equal(npz["nominal_footholds"], result.nominal_footholds)
        assert "nominal_phase_start_times" in npz


def test_summary_json_has_the_resolved_scenario(saved):
    result, paths, _ = saved
    with open(paths["summary"]) as f:
        summary = json.load(f)
    assert summary["recovered"] is True and summary["controller"] == "nmpc"  # the default
    assert summary["scenario"] == result.scenario.to_dict()
    assert summary["scenario"]["push"] == {"force": [0.0, 120.0], "step": 3, "time": 0.2, "duration": 0.05}
    assert summary["scenario"]["gait"]["number_of_steps"] == 8
    assert summary["scenario"]["controller"]["preset"] == "flat-foot" and "weights" in summary["scenario"]["controller"]
    for key in ("max_dcm_error_m", "fall_time_s", "ticks", "status_counts", "phase_start_times_s",
                "applied_impulse_Ns", "wall_time_s", "dcmpc_version"):
        assert key in summary


def test_a_failed_write_leaves_the_old_file(tmp_path, monkeypatch):
    from dcmpc import atomic

    target = tmp_path / "summary.json"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic.atomic_open(str(target), "w") as f:
            f.write("partial")
            raise RuntimeError("boom")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["summary.json"]


# ------------------------------------------------------------------ output folders
def test_a_rerun_without_the_figure_removes_the_old_one_and_keeps_other_files(tmp_path):
    out = tmp_path / "run"
    first = simulate({"push": {"force": [100.0, 0.0]}})
    first.save(str(out))
    (out / "notes.txt").write_text("the user's own file")
    second = simulate({"push": {"force": [150.0, 0.0]}})
    paths = second.save(str(out), figure=False)
    assert sorted(os.listdir(out)) == ["log.npz", "notes.txt", "summary.json"]
    assert set(paths) == {"log", "summary"}
    with open(out / "summary.json") as f:
        assert json.load(f)["scenario"]["push"]["force"] == [150.0, 0.0]


def test_a_failed_save_leaves_the_previous_run_whole(tmp_path, monkeypatch):
    out = tmp_path / "run"
    simulate({"push": {"force": [100.0, 0.0]}}).save(str(out))
    before = {name: (out / name).read_bytes() for name in os.listdir(out)}
    result = simulate({"push": {"force": [150.0, 0.0]}})

    def disk_full(self, *args, **kwargs):
        raise OSError(28, "No space left on device")

    import matplotlib.figure
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", disk_full)  # the last file of the set fails
    with pytest.raises(OSError, match="No space left"):
        result.save(str(out))
    assert {name: (out / name).read_bytes() for name in os.listdir(out)} == before  # no new log/summary beside old


def test_a_failed_save_at_the_cli_is_exit_2_and_keeps_the_previous_run(tmp_path, monkeypatch, capsys):
    from dcmpc import cli

    out = tmp_path / "run"
    assert cli.main(["simulate", "--out", str(out)]) == 0
    before = {name: (out / name).read_bytes() for name in os.listdir(out)}
    capsys.readouterr()

    def disk_full(self, *args, **kwargs):
        raise OSError(28, "No space left on device")

    import matplotlib.figure
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", disk_full)
    assert cli.main(["simulate", "--push-force", "150", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--out: cannot write results to" in err and "No space left on device" in err and "\n" not in err
    assert {name: (out / name).read_bytes() for name in os.listdir(out)} == before
