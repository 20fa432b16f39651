"""The command line a newcomer meets: the NMPC as the default, one name per flag (old spellings
still accepted), defaults and units in --help, suggestions for typos, JSON --out files, and the
README's synopsis naming only what the parser has."""
import json
import re
from pathlib import Path

import pytest

from conftest import run_cli
from dcmpc.cli import build_parser, main

README = Path(__file__).resolve().parents[2] / "README.md"


def _one_line_error(proc, expected):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert expected in lines[0], lines[0]


def test_the_default_controller_is_the_nmpc(tmp_path):
    assert main(["simulate", "--no-figure", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["controller"] == "nmpc" and s["preset"] == "flat-foot"


@pytest.mark.parametrize("args, controller, preset", [
    (["--preset", "fig5-hip"], "nmpc", "fig5-hip"),
    (["--disable", "stepping"], None, None),  # not a strategy name: the nmpc's own error, not 'ankle's
    (["--disable", "step-timing"], "nmpc", "flat-foot"),
    (["--preset", "baseline-flat-foot"], "baseline", None),
])
def test_a_preset_or_disable_implies_its_controller(tmp_path, args, controller, preset):
    proc = run_cli("simulate", *args, "--no-figure", "--out", tmp_path)
    if controller is None:
        _one_line_error(proc, "controller.disable")
        assert "not a key of controller type" not in proc.stderr
        return
    assert proc.returncode == 0, proc.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["controller"] == controller
    if preset:
        assert s["preset"] == preset
    else:
        assert s["baseline_preset"] == "baseline-flat-foot"


def test_fig5_presets_walk_in_place_as_in_the_paper(tmp_path):
    assert main(["simulate", "--preset", "fig5-step-timing", "--push-force", "200", "0", "--no-figure",
                 "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["scenario"]["gait"]["step_length"] == 0.0
    assert s["nmpc_parameters"]["limits"]["foot_speed_max"] == [2.0, 0.6]


def test_impulses_are_named_nominal_and_applied(tmp_path):
    assert main(["simulate", "--push-force", "470", "0", "--push-duration", "0.05", "--no-figure",
                 "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["nominal_impulse_Ns"] == pytest.approx([23.5, 0.0])          # F x duration (the paper's number)
    assert s["applied_impulse_Ns"] == pytest.approx([470 * 0.051, 0.0])   # 51 ticks of 1 ms (the released code)
    assert "impulse_Ns" not in s


def test_max_push_takes_the_simulate_spellings_and_writes_its_json(tmp_path):
    out = tmp_path / "mp.json"
    proc = run_cli("max-push", "--controller", "ankle", "--push-direction", "1", "0", "--push-step", "1",
                   "--push-time", "0.1", "--push-duration", "0.05", "--resolution", "40", "--quiet", "--out", out)
    assert proc.returncode == 0, proc.stderr
    printed, written = json.loads(proc.stdout), json.loads(out.read_text())
    assert printed == written and written["step"] == 1 and written["time_s"] == 0.1
    assert {"nominal_impulse_Ns", "applied_impulse_Ns"} <= set(written) and "impulse_Ns" not in written
    # the old spellings still work (hidden), and give the same search
    old = run_cli("max-push", "--controller", "ankle", "--direction", "1", "0", "--step", "1", "--time", "0.1",
                  "--duration", "0.05", "--resolution", "40", "--quiet")
    assert old.returncode == 0 and json.loads(old.stdout)["max_force_N"] == written["max_force_N"]


def test_help_shows_defaults_and_units_but_not_the_old_spellings():
    proc = run_cli("max-push", "--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    for piece in ("--push-direction DX DY", "--push-step K", "--push-time SECONDS", "--resolution NEWTONS",
                  "(default: 10.0 N)", "default: the scenario's, else 0.05", "--out FILE.json"):
        assert piece in text, piece
    for old in ("--direction ", "--step ", "--time ", "--duration "):
        assert old not in text.replace("--push-", "--PUSH-"), old
    sim = " ".join(run_cli("simulate", "--help").stdout.split())
    assert "default: the scenario's, else 200 0" in sim and "push force [N]" in sim
    bench = " ".join(run_cli("bench", "--help").stdout.split())
    assert "--qp-backend" in bench and "(default: riccati)" in bench and "--backend" not in bench


@pytest.mark.parametrize("args, expected", [
    (["simulat"], "did you mean 'simulate'?"),
    (["simulate", "--push-forse", "300", "0"], "unrecognized arguments: --push-forse 300 0 (did you mean --push-force?)"),
    (["max-push", "--resolutoin", "5"], "did you mean --resolution?"),
    (["simulate", "300"], "SCENARIO.toml: got the number '300', not a scenario file"),
])
def test_typos_get_the_closest_name(args, expected):
    _one_line_error(run_cli(*args), expected)


def test_readme_synopsis_names_what_the_parser_has():
    text = README.read_text(encoding="utf-8")
    block = re.search(r"```\n(dcmpc simulate .*?)```", text, re.S)
    assert block, "the README's command synopsis block is missing"
    synopsis = block.group(1).replace("\\\n", " ")
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    listed = set()
    for line in synopsis.splitlines():
        words = line.split("#")[0].split()
        if len(words) < 2 or words[0] != "dcmpc":
            continue
        name = words[1]
        assert name in sub.choices, f"README names a command the parser does not have: {name}"
        listed.add(name)
        p = sub.choices[name]
        if words[2].startswith("{"):  # "dcmpc fullbody {simulate,max-push} ...": the flags of every sub-command
            inner = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
            subs = words[2].strip("{}").split(",")
            assert set(subs) <= set(inner.choices), words[2]
            p = inner.choices[subs[0]]
        flags = {s for a in p._actions for s in a.option_strings if a.help != "==SUPPRESS=="}
        for w in words[2:]:
            flag = w.strip("[]").split("=")[0]
            if flag.startswith("--"):
                assert flag in flags, f"README: dcmpc {name} {flag} is not a flag of the parser"
        m = re.search(r"--controller \{([^}]*)\}", line)
        if m:
            from dcmpc import controllers
            assert m.group(1).split(",") == list(controllers.controller_types()), m.group(1)
    assert listed == set(sub.choices), f"README synopsis lacks: {set(sub.choices) - listed}"
