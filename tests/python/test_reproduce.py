"""`dcmpc reproduce --quick` end to end (the CI run of the issue): files, paper numbers, ceiling."""
import json
import os

import pytest

from dcmpc.cli import main
from dcmpc.experiments.reproduce.paper import PAPER
from dcmpc.experiments.reproduce.plan import make_plan


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    code = main(["reproduce", "--quick", "--out", str(out), "--workers", "2", "--quiet"])
    return code, out, json.loads((out / "results.json").read_text())


def test_quick_run_writes_results_and_every_figure(quick):
    code, out, res = quick
    assert code == 0 and res["failed_points"] == []
    assert (out / "results.md").stat().st_size > 1000
    names = " ".join(res["figures"])
    for fig in ("Fig. 3(a)", "Fig. 3(b)", "Fig. 3(a) animation (gif)", "Fig. 4", "Fig. 5", "Fig. 6", "Fig. 8",
                "attribution"):
        assert fig in names, fig
    for path in res["figures"].values():
        assert (out / path).stat().st_size > 10_000, path
    lines = (out / "sweep.jsonl").read_text().splitlines()
    plan = make_plan(True)
    assert len(lines) == len(plan.phase_one()) + len(res["attribution"])


def test_results_md_puts_every_paper_number_beside_ours(quick):
    _, out, res = quick
    md = (out / "results.md").read_text()
    for key in ("forward_push_Ns", "side_push_Ns", "no_step_timing_Ns", "no_step_timing_change_pct", "point_foot_Ns",
                "solve_time_mean_us"):
        paper = PAPER[key][0]
        rows = [r for r in res["comparisons"] if r["paper"] == paper]
        assert rows and all(r["ours"] is not None for r in rows), key
        assert f"| {paper:.1f} " in md


def test_the_table_shows_the_sweep_results_it_is_built_from(quick):
    # the forward/side rows come from the raw max-push records in sweep.jsonl (force x 0.05 s), and
    # results.md prints those values: a wiring error between the store, the report and the table fails
    _, out, res = quick
    records = [json.loads(line) for line in (out / "sweep.jsonl").read_text().splitlines()]

    def max_force(variant, direction):
        found = [r["result"]["max_force_N"] for r in records
                 if r["task"] == "max_push" and r["params"].get("controller") == "nmpc"
                 and r["params"].get("variant") == variant and r["params"].get("direction") == direction
                 and r["params"].get("preset") is None  # the paper's numbers: the Table I default, not nmpc-dominant
                 and r["params"].get("time_s") == 0.0 and not r["params"].get("disable")]
        assert len(found) == 1, (variant, direction)
        return found[0]

    md = (out / "results.md").read_text()
    rows = {r["quantity"]: r for r in res["comparisons"]}
    for variant, label in (("consistent", "consistent"), ("reference", "reference")):
        for direction, quantity in (([1.0, 0.0], f"max forward push, 2nd step start ({label})"),
                                    ([0.0, 1.0], f"max side push +y, 2nd step start ({label})"),
                                    ([0.0, -1.0], f"max side push -y, 2nd step start ({label})")):
            impulse = max_force(variant, direction) * 0.05
            assert rows[quantity]["ours"] == pytest.approx(impulse, abs=1e-9), quantity
            line = next(l for l in md.splitlines() if l.startswith(f"| {quantity} |"))
            difference = f"{impulse - rows[quantity]['paper']:+.1f}"
            difference = "0.0" if difference in ("+0.0", "-0.0") else difference  # no signed zero
            assert f"| {impulse:.1f} N s |" in line and f"| {difference} |" in line


def test_the_map_shares_compare_the_same_timings_for_every_row(quick):
    # the quick grid has the no-step-timing ablations at t = 0 only: every row's share of the ceiling
    # in that direction is then over t = 0 (as below the Fig. 4 panels), not each row over its own
    _, out, res = quick
    md = (out / "results.md").read_text()
    rows, ceiling = res["fig4"]["controllers"], {(c["direction"], c["time_s"]): c["nominal_impulse_Ns"]
                                                 for c in res["fig4"]["ceiling"]}
    for d in ("+x", "+y", "-y"):
        names = dict.fromkeys(r["controller"] for r in rows if r["direction"] == d)
        times = sorted(set.intersection(*({r["time_s"] for r in rows if r["direction"] == d and r["controller"] == n}
                                          for n in names)))
        section = md.split(f"### push {d}\n", 1)[1].split("###", 1)[0]
        assert f"share of ceiling (t = {', '.join(f'{t:g}' for t in times)} s) |" in section
        for name in names:
            ratios = [r["nominal_impulse_Ns"] / ceiling[(d, r["time_s"])] for r in rows
                      if r["controller"] == name and r["direction"] == d and r["time_s"] in times]
            line = next(l for l in section.splitlines() if l.startswith(f"| {name} |"))
            assert line.endswith(f"| {round(100 * sum(ratios) / len(ratios)):.0f} % |"), (d, line)
    assert "share of ceiling (t = 0 s)" in md.split("### push +x", 1)[1].split("###", 1)[0]  # the quick ablation


def test_no_controller_exceeds_the_ceiling_on_the_map(quick):
    _, _, res = quick
    ceiling = {(c["direction"], c["time_s"]): c["nominal_impulse_Ns"] for c in res["fig4"]["ceiling"]}
    assert len(ceiling) == 3 * len(res["plan"]["times_s"])
    checked = 0
    for r in res["fig4"]["controllers"]:
        if (r["direction"], r["time_s"]) in ceiling:
            assert r["nominal_impulse_Ns"] <= ceiling[(r["direction"], r["time_s"])] + 1e-9, r
            checked += 1
    assert checked >= 18


def test_attribution_shares_close_and_the_fig5_presets_pick_their_strategy(quick):
    _, _, res = quick
    for r in res["attribution"]:
        a = r["attribution"]  # the terms (command channels) add up to the disturbance (error, push channels)
        assert abs(sum(a["contributions_m"].values()) - a["disturbance_m"]) < 1e-8
    walks = res["walks"]
    assert all(walks[p]["recovered"] for p in ("fig5-ankle", "fig5-hip", "fig5-step-position", "fig5-step-timing"))
    shares = {p: walks[p]["attribution"]["shares"] for p in ("fig5-ankle", "fig5-step-position")}
    assert shares["fig5-ankle"]["ankle"] > shares["fig5-step-position"]["ankle"]
    assert shares["fig5-step-position"]["step_position"] > shares["fig5-ankle"]["step_position"]


def test_the_main_job_run_twice_reuses_its_results(quick, capsys):
    _, out, first = quick
    capsys.readouterr()
    assert main(["reproduce", "--quick", "--out", str(out), "--workers", "0", "--no-figures"]) == 0
    captured = capsys.readouterr()
    assert "continuing the run in" in captured.err and captured.out.strip() == str(out / "results.md")
    again = json.loads((out / "results.json").read_text())
    assert again["sweep"]["computed"] == 0 and again["sweep"]["resumed"] == first["sweep"]["points"]
    assert again["fig4"] == first["fig4"]


def test_another_runs_folder_is_not_mixed_in(tmp_path):
    from dcmpc.experiments.reproduce import manifest

    run = manifest.make({"quick": True, "plan": {"times": [0.0, 0.2]}})
    assert manifest.choose_folder(str(tmp_path / "new"), run, resume=False) == (str(tmp_path / "new"), False, "")
    old = tmp_path / "old"
    old.mkdir()
    manifest.write(str(old), dict(run, dcmpc_version="0.0.1"))
    (old / "sweep.jsonl").write_text("")
    folder, cont, why = manifest.choose_folder(str(old), run, resume=False)
    assert folder == str(old) + "-2" and not cont and "dcmpc 0.0.1 there" in why
    with pytest.raises(ValueError, match="another run's results"):
        manifest.choose_folder(str(old), run, resume=True)
    manifest.write(str(old), dict(run, settings={"quick": False, "plan": {"times": [0.0, 0.2]}}))
    assert "quick: false there, true now" in manifest.choose_folder(str(old), run, resume=False)[2].lower()
    manifest.write(str(old), run)
    assert manifest.choose_folder(str(old), run, resume=False)[:2] == (str(old), True)


def test_bad_workers_name_the_flag(quick, capsys):
    _, out, _ = quick
    capsys.readouterr()
    assert main(["reproduce", "--quick", "--out", str(out / "x"), "--workers", "-3", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "workers: must be an integer in [0, 256]" in err and "--workers" in err and "Traceback" not in err
    assert not os.path.exists(out / "x" / "results.json")
