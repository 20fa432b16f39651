"""Rerun recordings (--rerun FILE.rrd): the file passes the rerun CLI's own check (rrd verify) and
holds every logged channel (one time series per channel, one row per tick) and the 3-D scene."""
import os
import re
import subprocess
import sys

import numpy as np
import pytest

rr = pytest.importorskip("rerun")

from dcmpc.recording_rerun import RERUN_SDK_VERSION, SCENE_ENTITIES, signal_entity  # noqa: E402

RERUN = os.path.join(os.path.dirname(sys.executable), "rerun")
ENV = {**os.environ, "RERUN_ANALYTICS": "false"}


def rrd_entities(path):
    """entity path -> rows, and entity path -> its data columns, from `rerun rrd print` (one line per chunk)."""
    out = subprocess.run([RERUN, "rrd", "print", path], capture_output=True, text=True, env=ENV, check=True).stdout
    rows, columns = {}, {}
    for m in re.finditer(r"with (\d+) rows .*? - (/\S+) - data columns: \[([^\]]*)\]", out):
        rows[m.group(2)] = rows.get(m.group(2), 0) + int(m.group(1))
        columns.setdefault(m.group(2), set()).update(m.group(3).replace(",", " ").split())
    return rows, columns


def test_pinned_version_is_installed():
    assert rr.__version__ == RERUN_SDK_VERSION


def test_pushed_walk_recording_verifies_and_holds_every_channel(tmp_path):
    rrd, out = str(tmp_path / "walk.rrd"), str(tmp_path / "out")
    cmd = [sys.executable, "-m", "dcmpc", "simulate", "--walk-velocity", "0.3", "0", "0.1", "--duration", "4",
           "--push-at", "2.0", "--push-force", "0", "150", "--no-figure", "--out", out, "--rerun", rrd]
    run = subprocess.run(cmd, capture_output=True, text=True, env=ENV)
    assert run.returncode == 0, run.stderr
    assert "rerun " + rrd in run.stdout
    check = subprocess.run([RERUN, "rrd", "verify", rrd], capture_output=True, text=True, env=ENV)
    assert check.returncode == 0, check.stderr
    with np.load(os.path.join(out, "log.npz")) as z:
        keys = list(z.keys())
        channels = [k for k in keys if z[k].ndim == 1 and len(z[k]) > 100]
        ticks = len(z["t"])
        push = z["push_force_y"]
    assert push.max() > 100.0  # the walk was pushed
    rows, columns = rrd_entities(rrd)
    assert len(channels) > 40
    for name in channels:
        assert rows.get("/" + signal_entity(name)) == ticks, name
    for entity in SCENE_ENTITIES:
        assert "/" + entity in rows, entity
    # the push arrow while the push acts, cleared otherwise
    assert any(c.startswith("Arrows3D:vectors") for c in columns["/world/push"]), columns["/world/push"]
    assert any(c.startswith("Clear") for c in columns["/world/push"]), columns["/world/push"]


def test_bad_rerun_path_is_a_usage_error(tmp_path):
    run = subprocess.run([sys.executable, "-m", "dcmpc", "simulate", "--no-figure", "--out", str(tmp_path / "o"),
                          "--rerun", str(tmp_path)], capture_output=True, text=True, env=ENV)
    assert run.returncode != 0
    assert "--rerun" in run.stderr and "folder" in run.stderr


def test_fullbody_walk_recording_holds_its_own_channels(tmp_path):
    pytest.importorskip("mujoco")
    rrd, out = str(tmp_path / "fb.rrd"), str(tmp_path / "out")
    cmd = [sys.executable, "-m", "dcmpc", "fullbody", "simulate", "--robot", "gazelle-like", "--push-force", "0", "80",
           "--no-figure", "--out", out, "--rerun", rrd]
    run = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=900)
    assert run.returncode == 0, run.stderr
    assert subprocess.run([RERUN, "rrd", "verify", rrd], capture_output=True, env=ENV).returncode == 0
    with np.load(os.path.join(out, "log.npz")) as z:
        ticks = len(z["t"])
    rows, _ = rrd_entities(rrd)
    for name in ("foot_force_left", "measured_zmp_x", "pelvis_z", "dcm_error_y"):  # the full body's and the LIPFM's
        assert rows.get("/" + signal_entity(name)) == ticks, name
    assert rows["/world/com"] > 0
