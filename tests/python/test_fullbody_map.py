"""``dcmpc fullbody map``: the full-body max-push map beside the LIPFM's on the Dask sweep engine.

The settings checks, the summary/markdown/figure from records, and a tiny G1 map (one map point = 2
sweep points, full body and LIPFM; a 2-step walk, one force per point) on one Dask worker, then
resumed after one record was lost: only that point runs again and the results are the same. The tiny map needs mujoco, pin
and example-robot-data (skipped without them)."""
import json

import numpy as np
import pytest

from conftest import run_cli
from dcmpc.errors import ScenarioError
from dcmpc.fullbody import push_map


def test_map_points_pair_the_full_body_with_the_lipfm_and_check_their_settings():
    pts = push_map.map_points("g1", ["+x", "-y"], [0.0, 0.2], steps=3, resolution=20, start=40, cap=400)
    assert len(pts) == 8 and len({p.id for p in pts}) == 8
    assert [p.params["plant"] for p in pts[:2]] == ["fullbody", "lipfm"]
    for a, b in zip(pts[::2], pts[1::2]):  # the same search at the same point for both plants
        assert {k: v for k, v in a.params.items() if k != "plant"} == {k: v for k, v in b.params.items() if k != "plant"}
    assert pts[0].params["overrides"] == {"gait.number_of_steps": 3} and pts[0].task == push_map.TASK
    assert push_map.map_points("g1", ["+x"], [0.0])[0].id == push_map.map_points("g1", ["forward"], [0.0])[0].id
    assert push_map.direction_names(["+x,-y", "left", "right"]) == ["+x", "-y", "+y"]
    for kwargs, key in ((dict(directions=["up"]), "map.directions"), (dict(times=[3.0]), "map.times"),
                        (dict(times=[]), "map.times"), (dict(steps=0), "gait.number_of_steps"),
                        (dict(resolution=0), "max_push.resolution"), (dict(start=500, cap=100), "max_push.cap"),
                        (dict(controller="magic"), "controller.type"), (dict(robot="asimo"), "fullbody.robot")):
        with pytest.raises(ScenarioError) as err:
            push_map.map_points(**kwargs)
        assert key in str(err.value)


def test_cli_map_refuses_bad_settings_before_writing(tmp_path):
    out = tmp_path / "m"
    p = run_cli("fullbody", "map", "--directions", "up", "--out", out, "--workers", "0")
    assert p.returncode == 2 and "map.directions" in p.stderr and "Traceback" not in p.stderr
    assert not out.exists()
    p = run_cli("fullbody", "map", "--robot", "asimo", "--out", out)
    assert p.returncode == 2 and "--robot" in p.stderr


def _fake_records(points, forces):
    return {p.id: {"result": {"max_force_N": f, "capped": False, "first_failing_force_N": f + 10,
                              "monotone_check": {"passed": True}, "evaluations": 5, "trace": []}}
            for p, f in zip(points, forces) if f is not None}


def test_summary_markdown_and_figure(tmp_path):
    from dcmpc.plots import save
    from dcmpc.plots.fullbody_map import fullbody_map_figure

    pts = push_map.map_points("g1", ["+x", "+y"], [0.0, 0.2])
    cells = push_map.summarise(pts, _fake_records(pts, [300, 400, 350, 500, 60, 250, None, 360]))
    by = {(c["direction"], c["time_s"]): c for c in cells}
    assert by[("+x", 0.0)]["ratio"] == pytest.approx(0.75) and by[("+y", 0.0)]["ratio"] == pytest.approx(0.24)
    assert by[("+y", 0.2)]["fullbody"] is None and by[("+y", 0.2)]["ratio"] is None
    summary = {"robot": "g1", "step": 2, "steps": 4, "duration_s": 0.05, "resolution_N": 10.0, "controller": "nmpc",
               "cells": cells, "points": 8, "computed": 7, "resumed": 0, "failed_points": []}
    md = push_map.markdown(summary)
    assert "300 / 400 N (75 %)" in md and "– / 360 N" in md
    path = save(fullbody_map_figure(summary), str(tmp_path / "map.png"))
    assert (tmp_path / "map.png").stat().st_size > 10000 and path.endswith("map.png")


def _humanoids_available():
    try:
        import mujoco  # noqa: F401
        import pinocchio  # noqa: F401

        from dcmpc.fullbody.humanoids import robots_folder

        robots_folder()
    except ImportError:
        return False
    return True


@pytest.mark.skipif(not _humanoids_available(), reason="needs mujoco, pin and example-robot-data ('.[fullbody]')")
def test_tiny_g1_map_on_dask_is_written_per_point_and_resumes(tmp_path):
    out = tmp_path / "map"
    args = ["fullbody", "map", "--robot", "g1", "--out", out, "--directions", "right", "--times", "0.2",
            "--steps", "2", "--push-step", "1", "--resolution", "50", "--start", "50", "--cap", "50",
            "--no-monotone-check", "--workers", "1"]
    p = run_cli(*args, timeout=900)
    assert p.returncode == 0, p.stderr
    assert p.stderr.count("sweep: [") == 2  # progress: one line per finished point
    lines = (out / "map.jsonl").read_text(encoding="utf-8").splitlines()
    recs = [json.loads(x) for x in lines]
    assert len(recs) == 2 and {r["result"]["plant"] for r in recs} == {"fullbody", "lipfm"}
    for r in recs:  # one force tried: 50 N recovered (capped) or fell (then the unpushed walk is run)
        assert r["result"]["trace"][0][0] == 50.0 and r["result"]["max_force_N"] in (0.0, 50.0)
    summary = json.loads((out / "map.json").read_text(encoding="utf-8"))
    assert len(summary["cells"]) == 1 and summary["computed"] == 2 and summary["resumed"] == 0
    assert (out / "map.png").stat().st_size > 10000 and "full body / LIPFM" in (out / "map.md").read_text()
    # a crash loses only the point in flight: drop one LIPFM record (as if killed before it was written)
    lipfm = next(i for i, r in enumerate(recs) if r["result"]["plant"] == "lipfm")
    (out / "map.jsonl").write_text("".join(x + "\n" for i, x in enumerate(lines) if i != lipfm), encoding="utf-8")
    p2 = run_cli(*args, "--resume", timeout=900)
    assert p2.returncode == 0, p2.stderr
    again = json.loads((out / "map.json").read_text(encoding="utf-8"))
    assert again["computed"] == 1 and again["resumed"] == 1
    assert again["cells"] == summary["cells"]
    ids = [json.loads(x)["id"] for x in (out / "map.jsonl").read_text(encoding="utf-8").splitlines()]
    assert sorted(ids) == sorted(r["id"] for r in recs)  # every point exactly once
    # without --resume an existing results file is refused (nothing computed is overwritten)
    p3 = run_cli(*args, timeout=300)
    assert p3.returncode == 2 and "resume" in p3.stderr
    assert np.isfinite([c["ratio"] for c in again["cells"] if c["ratio"] is not None]).all()
