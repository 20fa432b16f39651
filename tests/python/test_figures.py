"""Figure functions: they draw from short walks / synthetic records, save non-empty files, label their axes."""
import math
import os

import numpy as np
import pytest

from dcmpc import simulate
from dcmpc.experiments.attribution import TERMS, attribute
from dcmpc.plots import (attribution_figure, experiment_figure, overlay_figure, robustness_map_figure, save)
from dcmpc.plots.animation import ffmpeg_available, frame_indices, write_animation, write_animations
from dcmpc.plots.experiment import PAPER_MEAN_SOLVE_US, solve_time_stats
from dcmpc.plots.robustness_map import ceiling_fractions
from dcmpc.presets.profiles import fig8_profile_path

SHORT = {"gait.number_of_steps": 4, "push.step": 2, "push.time": 0.0, "push.duration": 0.05}


@pytest.fixture(scope="module")
def pushed():
    return simulate(overrides=dict(SHORT, **{"controller.type": "nmpc", "push.force": [250.0, 0.0]}))


@pytest.fixture(scope="module")
def ankle_run():
    return simulate(overrides=dict(SHORT, **{"controller.type": "ankle", "push.force": [120.0, 0.0]}))


def _texts(fig):
    out = [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel(), ax.get_title(), ax.get_title(loc="left")]
        out += [t.get_text() for t in ax.texts]
        if ax.get_legend():
            out += [t.get_text() for t in ax.get_legend().get_texts()]
    for legend in fig.legends:
        out += [t.get_text() for t in legend.get_texts()]
    if fig._suptitle is not None:
        out.append(fig._suptitle.get_text())
    return [t for t in out if t]


def _saved(fig, path):
    save(fig, str(path))
    assert os.path.getsize(path) > 10_000
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def _map_records(frac):
    recs, ceil = [], []
    for d, base in (("+x", 30.0), ("+y", 20.0), ("-y", 18.0)):
        for t in (0.0, 0.1, 0.2, 0.3):
            c = base + 10 * t
            ceil.append({"controller": "ceiling", "direction": d, "time_s": t, "max_force_N": c / 0.05,
                         "nominal_impulse_Ns": c, "capped": False})
            for name, f in frac.items():
                recs.append({"controller": name, "direction": d, "time_s": t, "max_force_N": f * c / 0.05,
                             "nominal_impulse_Ns": f * c, "capped": name == "nmpc" and t == 0.3})
    return recs, ceil


def test_robustness_map(tmp_path):
    recs, ceil = _map_records({"nmpc": 0.8, "baseline": 0.5})
    fr = ceiling_fractions(recs, ceil)
    assert fr["nmpc"]["+x"] == pytest.approx(0.8) and fr["baseline"]["-y"] == pytest.approx(0.5)
    fig = robustness_map_figure(recs, ceil, paper=[{"direction": "+x", "time_s": 0.0, "nominal_impulse_Ns": 23.5,
                                                    "label": "paper 23.5 N·s"}])
    texts = _texts(fig)
    assert "max. recoverable nominal impulse F·Δt [N·s]" in texts
    secondary = [c for ax in fig.axes for c in ax.child_axes]
    assert sum("force [N]" in c.get_ylabel() for c in secondary) == 3  # right-hand force axes
    shares = [t for t in texts if t.startswith("share of the ceiling")]
    assert len(shares) == 3 and all("nmpc: 80 %" in t and "baseline: 50 %" in t for t in shares)
    assert {"nmpc", "baseline", "theoretical ceiling", "paper's stated push (paper 23.5 N·s)"} <= set(texts)
    # the shares sit in their own row below the curves, never over them
    plots = [ax for ax in fig.axes if ax.get_title()]
    boxes = [ax for ax in fig.axes if not ax.get_title() and not ax.axison]
    assert len(plots) == 3 and len(boxes) == 3
    assert all(b.get_position().y1 <= min(p.get_position().y0 for p in plots) for b in boxes)
    assert not any("above the ceiling" in t for t in texts)
    _saved(fig, tmp_path / "map.png")


def test_robustness_map_flags_a_point_above_the_ceiling():
    recs, ceil = _map_records({"nmpc": 0.8})
    bad = [dict(r, nominal_impulse_Ns=1.2 * r["nominal_impulse_Ns"] / 0.8) if r["direction"] == "+y" and r["time_s"] == 0.1 else r
           for r in recs]
    texts = _texts(robustness_map_figure(bad, ceil))
    assert "above the ceiling at 0.1 s" in texts


def test_robustness_map_without_ceiling(tmp_path):
    recs, _ = _map_records({"nmpc": 0.8})
    fig = robustness_map_figure(recs, None)
    texts = _texts(fig)
    assert "theoretical ceiling" not in texts and not any("of the ceiling" in t for t in texts)
    _saved(fig, tmp_path / "map.png")
    with pytest.raises(ValueError, match="direction"):
        robustness_map_figure([dict(recs[0], direction="+z")])
    with pytest.raises(ValueError, match="nominal_impulse_Ns"):
        robustness_map_figure([{"controller": "a", "direction": "+x", "time_s": 0.0}])


def test_attribution_bars(tmp_path, pushed):
    a = attribute(pushed)
    synthetic = {k: 0.0 for k in TERMS}
    synthetic.update(ankle=0.9, hip=-0.1, step_position=0.2)
    records = [{"direction": "+x", "time_s": 0.0, "attribution": a},
               {"direction": "+x", "time_s": 0.2, "shares": synthetic},
               {"direction": "+y", "time_s": 0.0, "shares": {k: None for k in TERMS}}]  # unpushed: n/a
    fig = attribution_figure(records)
    texts = _texts(fig)
    assert "share of the correction [–]" in texts and "ankle (p_c)" in texts and "n/a" in texts
    ax = fig.axes[0]
    # the bars of the synthetic record span [−0.1, 1.1]: positives stacked up, the negative part down
    bars = [p for p in ax.patches if math.isclose(p.get_x() + p.get_width() / 2, 0.2)]
    ends = [e for p in bars for e in (p.get_y(), p.get_y() + p.get_height())]
    assert min(ends) == pytest.approx(-0.1) and max(ends) == pytest.approx(1.1)
    _saved(fig, tmp_path / "attribution.png")


def test_overlay(tmp_path, pushed, ankle_run):
    fig = overlay_figure({"nmpc": pushed, "ankle": ankle_run})
    texts = _texts(fig)
    assert any(t.startswith("nmpc (recovered") for t in texts) and any(t.startswith("ankle (") for t in texts)
    assert "time [s]" in texts and any("[m]" in t for t in texts) and any("deg/s²" in t for t in texts)
    lo, hi = fig.axes[0].get_xlim()
    assert lo == pytest.approx(pushed.core_summary["push_start_time_s"] - 0.5)
    _saved(fig, tmp_path / "overlay.png")
    with pytest.raises(ValueError):
        overlay_figure({})


def test_experiment_figure(tmp_path):
    r = simulate(overrides={"controller.type": "nmpc", "controller.preset": "experiment", "gait.step_length": 0.0,
                            "gait.number_of_steps": 4, "push.profile": fig8_profile_path(), "push.step": 2,
                            "push.time": 0.2})
    stats = solve_time_stats(r)
    assert stats["calls"] == r.core_summary["controller_calls"]
    assert stats["median"] == pytest.approx(r.call_statistics()["solve_time_us"]["median"])
    fig = experiment_figure(r)
    texts = _texts(fig)
    assert f"paper mean {PAPER_MEAN_SOLVE_US:.1f} µs" in texts
    assert any(t.startswith("median ") for t in texts) and any(t.startswith("p99 ") for t in texts)
    assert "solve time per controller call [µs]" in texts and "push force [N]" in texts
    assert any("peak 348.1 N" in t for t in texts)
    _saved(fig, tmp_path / "fig8.png")


def test_animation_gif(tmp_path, pushed):
    path = str(tmp_path / "walk.gif")
    n = len(frame_indices(pushed, 4))
    assert write_animation(pushed, path, fps=4) == path
    import imageio.v3 as iio

    frames = iio.imread(path, index=None)
    assert frames.shape[0] == n and frames.shape[1:3] == (288, 640)
    assert frames[0].std() > 1.0  # not blank
    assert not [f for f in os.listdir(tmp_path) if ".part" in f]


@pytest.mark.skipif(not ffmpeg_available(), reason="imageio-ffmpeg not installed")
def test_animation_mp4_and_both(tmp_path, pushed):
    out = write_animations(pushed, str(tmp_path / "walk"), fps=4, time_window=(2.0, 3.0))
    assert set(out) == {"gif", "mp4"}
    for p in out.values():
        assert os.path.getsize(p) > 1000


def test_animation_bad_input(tmp_path, pushed):
    with pytest.raises(ValueError, match="gif or .mp4"):
        write_animation(pushed, str(tmp_path / "walk.avi"))
    with pytest.raises(ValueError, match="fps"):
        write_animation(pushed, str(tmp_path / "walk.gif"), fps=0)
    with pytest.raises(ValueError, match="time_window"):
        frame_indices(pushed, 25, time_window=(2.0, 1.0))
    assert not os.listdir(tmp_path)


def test_attribution_figure_terms_are_the_analysis_terms():
    # the figure names its terms itself (plots stay below the experiments); they must be the same
    from dcmpc.experiments.attribution import TERMS
    from dcmpc.plots.attribution import TERMS as FIGURE_TERMS

    assert FIGURE_TERMS == TERMS


def test_response_figure_top_view_draws_the_soles_at_their_heading():
    from matplotlib.patches import Rectangle

    from dcmpc import footsteps
    from dcmpc.plots.response import response_figure

    def angles(result):
        fig = response_figure(result)
        top = fig.axes[0]
        return sorted({round(p.get_angle(), 6) for p in top.patches if isinstance(p, Rectangle)})

    steps = footsteps.turn_steps(math.radians(60), 0.55, straight_before=1, straight_after=1)
    turn = simulate({"gait": {"steps": steps}, "controller": {"type": "ankle"}, "push": {"force": [0.0, 0.0]}})
    drawn = angles(turn)
    for s in steps:  # every planned heading is drawn (degrees)
        assert any(abs(a - math.degrees(s["yaw"])) < 1e-6 for a in drawn), (s["yaw"], drawn)
    straight = simulate({"controller": {"type": "ankle"}, "gait": {"number_of_steps": 2}, "push": {"force": [0.0, 0.0]}})
    assert angles(straight) == [0.0]
