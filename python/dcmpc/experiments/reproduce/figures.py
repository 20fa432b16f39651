"""The figures of ``dcmpc reproduce`` (PNG, written atomically): name -> file (relative to out)."""
from __future__ import annotations

import os
from typing import Any, Dict, Mapping

from ...plots import response_figure, save
from ...plots.animation import write_animations
from ...plots.attribution import attribution_figure
from ...plots.experiment import experiment_figure
from ...plots.overlay import overlay_figure
from ...plots.robustness_map import robustness_map_figure
from .paper import value
from .runs import FIG5_PRESETS


def make_figures(out_dir: str, results: Mapping[str, Any], walks: Mapping[str, Any], *, quick: bool) -> Dict[str, str]:
    files: Dict[str, str] = {}

    def put(name: str, fig, filename: str) -> None:
        save(fig, os.path.join(out_dir, filename))
        files[name] = filename

    put("Fig. 3(a) forward push 470 N", response_figure(walks["fig3a"]), "fig3a_forward_push.png")
    put("Fig. 3(b) side push 320 N", response_figure(walks["fig3b"]), "fig3b_side_push.png")
    for kind, path in write_animations(walks["fig3a"], os.path.join(out_dir, "fig3a_animation"), fps=20,
                                       time_window=(1.6, 4.6)).items():
        files[f"Fig. 3(a) animation ({kind})"] = os.path.basename(path)
    # the paper's Fig. 4 curves exist only as a plot: its stated pushes are marked instead
    paper = [{"direction": "+x", "time_s": 0.0, "nominal_impulse_Ns": value("forward_push_Ns"), "label": "Fig. 3(a)"},
             {"direction": "+y", "time_s": 0.0, "nominal_impulse_Ns": value("side_push_Ns"), "label": "Fig. 3(b)"},
             {"direction": "-y", "time_s": 0.0, "nominal_impulse_Ns": value("side_push_Ns"), "label": "Fig. 3(b)"}]
    fig4 = results["fig4"]
    put("Fig. 4 max push vs timing, with the ceiling",
        robustness_map_figure(fig4["controllers"], fig4["ceiling"], duration_s=results["plan"]["duration_s"],
                              paper=paper, title="Maximum recoverable push vs push timing (2nd step)"
                              + (" — quick grid" if quick else "")), "fig4_max_push_map.png")
    if results["attribution"]:
        put("Strategy attribution", attribution_figure(results["attribution"],
                                                       title="Who corrected the DCM error (pushes at "
                                                       f"{100 * results['plan']['attribution_fraction']:.0f} % of "
                                                       "the max)"), "attribution.png")
    put("Fig. 5 strategy presets, 200 N", overlay_figure([(p.replace("fig5-", ""), walks[p]) for p in FIG5_PRESETS],
                                                          title="Fig. 5: strategy chosen by the weights (200 N, walking in place)"),
        "fig5_strategy_presets.png")
    put("Fig. 6 point foot, 290 N at 0.4 s", response_figure(walks["fig6"]), "fig6_point_foot.png")
    put("Fig. 8 experiment preset, measured-style push",
        experiment_figure(walks["fig8"], title="Fig. 8: experiment preset (H = 10, 2 ms loop) under the "
                          "measured-style push"), "fig8_experiment.png")
    return files
