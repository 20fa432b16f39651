"""Result of one simulated walk: every logged signal as a numpy array, footholds, summary, files."""
from __future__ import annotations

import os
from typing import Any, Dict, List, Mapping, Optional

import numpy as np

from . import controllers, verdict
from .atomic import write_json
from .outdir import write_set
from .scenario import Scenario
from .version import __version__


class Result:
    """Outcome of :func:`dcmpc.simulate`.

    Signals are 1-D arrays with one sample per control tick (units in the channel names' docs of
    ``walking_loop.cpp``: m, m/s, s, N, rad, rad/s, rad/s^2; ``support``: 0 double, 1 left, 2 right).
    Access them as ``result.signals["dcm_error_x"]``, ``result["dcm_error_x"]`` or
    ``result.dcm_error_x``.

    Attributes:
        scenario: the validated :class:`~dcmpc.scenario.Scenario`.
        signals: channel name -> array (read-only views of one log matrix).
        channels: channel names in log order.
        t: time since the walk began [s] (same as ``signals["t"]``).
        footholds: (phases x 2) reference ZMP per phase after step adaptation [m, world].
        nominal_footholds: (phases x 2) the unadapted plan [m, world].
        nominal_phase_start_times: (phases + 1) nominal start of each phase and the walk's end [s].
        core_summary: the C++ summary dict (see :meth:`summary`).
        wall_time_s: wall time of the C++ run [s].
    """

    def __init__(self, scenario: Scenario, controller_name: str, log: np.ndarray, channels: List[str],
                 footholds: np.ndarray, nominal_footholds: np.ndarray, nominal_phase_start_times: List[float],
                 core_summary: Mapping[str, Any], wall_time_s: float):
        self.scenario = scenario
        self.controller = controller_name
        self.log = np.asarray(log, dtype=float)
        self.log.setflags(write=False)
        self.channels = list(channels)
        self.signals: Dict[str, np.ndarray] = {name: self.log[:, i] for i, name in enumerate(self.channels)}
        self.footholds = np.asarray(footholds, dtype=float)
        self.nominal_footholds = np.asarray(nominal_footholds, dtype=float)
        self.nominal_phase_start_times = np.asarray(nominal_phase_start_times, dtype=float)
        self.core_summary = dict(core_summary)
        self.wall_time_s = float(wall_time_s)

    # -- signal access --------------------------------------------------------------------------
    @property
    def t(self) -> np.ndarray:
        return self.signals["t"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def __contains__(self, name: str) -> bool:
        return name in self.signals

    def __getattr__(self, name: str) -> np.ndarray:
        signals = self.__dict__.get("signals")
        if signals is not None and name in signals:
            return signals[name]
        raise AttributeError(f"{type(self).__name__} has no attribute or signal {name!r}")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self.signals))

    def __repr__(self) -> str:
        s = self.core_summary
        return (f"<Result {self.controller}: {self.outcome()}, max |DCM error| {s['max_dcm_error_m']:.4f} m, "
                f"{len(self.t)} ticks>")

    # -- summary --------------------------------------------------------------------------------
    @property
    def recovered(self) -> bool:
        """The verdict of :mod:`dcmpc.verdict`: push complete, no fall, came to rest."""
        return verdict.recovered(self.core_summary)

    def outcome(self) -> str:
        """``"recovered"`` or why not (:func:`dcmpc.verdict.outcome`): ``"FELL at 3.031 s"``,
        ``"NOT RECOVERED: the push outlasted the walk (...)"``, ``"NOT RECOVERED: not at rest ..."``."""
        return verdict.outcome(self.core_summary, self.scenario.simulation["rest_dcm_error"])

    def end_offset_from_plan(self) -> np.ndarray:
        """Where the final stance's centre ended minus where it was planned [m] (x, y): step changes
        move every later foothold, so a recovered walk may end elsewhere."""
        return self.footholds[-1] - self.nominal_footholds[-1]

    def summary(self) -> Dict[str, Any]:
        """JSON-ready summary: the C++ summary fields (``recovered`` = push complete, no fall, came to
        rest: :mod:`dcmpc.verdict`; ``push_complete``, ``came_to_rest``, ``standing_time_s``,
        ``final_dcm_error_m``, ``applied_impulse_Ns``: what the plant received, ``planned_impulse_Ns``:
        what it receives when the whole push acts, ...) plus ``outcome`` (the verdict in words),
        ``nominal_impulse_Ns`` (force x duration, :meth:`Scenario.nominal_impulse`),
        ``end_offset_from_plan_m`` and ``end_distance_from_plan_m`` (final stance minus the planned
        one; not part of the verdict), ``controller``, ``scenario`` (as resolved),
        ``scenario_file``, ``wall_time_s``, ``real_time_factor``, ``dcmpc_version``, the controller
        call statistics (``solve_time_us`` median/p99/max over the controller calls,
        ``max_sqp_iterations``, ``max_qp_iterations``) and the controller type's own fields (nmpc:
        ``preset``, ``variant``, ``disabled``, ``qp_backend``, ``nmpc_parameters``)."""
        out: Dict[str, Any] = {"controller": self.controller}
        out.update(_plain(self.core_summary))
        out["recovered"] = self.recovered
        out["outcome"] = self.outcome()
        offset = self.end_offset_from_plan()
        out["end_offset_from_plan_m"] = [float(offset[0]), float(offset[1])]
        out["end_distance_from_plan_m"] = float(np.hypot(*offset))
        out["nominal_impulse_Ns"] = list(self.scenario.nominal_impulse())
        out.update(self.call_statistics())
        out.update(_plain(controllers.summary_fields(self.scenario.controller, self.scenario)))
        sim_time = float(self.t[-1] + self.scenario.simulation["tick"]) if len(self.t) else 0.0
        out["wall_time_s"] = self.wall_time_s
        out["real_time_factor"] = sim_time / self.wall_time_s if self.wall_time_s > 0 else None
        out["scenario_file"] = self.scenario.source
        out["scenario"] = self.scenario.to_dict()
        out["dcmpc_version"] = __version__
        return out

    def controller_calls(self) -> np.ndarray:
        """Boolean mask of the ticks on which the controller was called (every control period)."""
        every = max(1, round(self.scenario.simulation["control_period"] / self.scenario.simulation["tick"]))
        return np.arange(len(self.t)) % every == 0

    def call_statistics(self) -> Dict[str, Any]:
        """Solve time [us] (median, 99th percentile, max) and the largest SQP/QP iteration counts
        over the controller calls (None when nothing was called)."""
        calls = self.controller_calls()
        if not np.any(calls):
            return {"solve_time_us": None, "max_sqp_iterations": None, "max_qp_iterations": None}
        t = self.signals["solve_time_us"][calls]
        return {"solve_time_us": {"median": float(np.median(t)), "p99": float(np.percentile(t, 99)),
                                  "max": float(np.max(t))},
                "max_sqp_iterations": int(np.max(self.signals["sqp_iterations"][calls])),
                "max_qp_iterations": int(np.max(self.signals["qp_iterations"][calls]))}

    # -- files ----------------------------------------------------------------------------------
    def figure(self):
        """The Fig.-3-style response figure (a matplotlib Figure, Agg canvas, no display needed)."""
        from .plots import response_figure

        return response_figure(self)

    #: the files :meth:`save` writes (and removes when a later save does not write them)
    FILES = {"log": "log.npz", "summary": "summary.json", "figure": "figure.png"}

    def save(self, out_dir: str, figure: bool = True) -> Dict[str, str]:
        """Write ``log.npz`` (every signal + footholds), ``summary.json`` and ``figure.png``.

        The files are written into a temporary folder inside ``out_dir`` and moved in together
        (:func:`dcmpc.outdir.write_set`): a failed save (e.g. a full disk) leaves ``out_dir`` as it
        was, and a save without the figure removes an older ``figure.png``. Returns name -> path.

        Raises:
            OSError: a file could not be written (nothing of this save is left behind).
        """
        def write_log(path: str) -> None:
            with open(path, "wb") as f:
                np.savez_compressed(f, **self.signals, footholds=self.footholds,
                                    nominal_footholds=self.nominal_footholds,
                                    nominal_phase_start_times=self.nominal_phase_start_times)
                f.flush()
                os.fsync(f.fileno())

        def write_figure(path: str) -> None:
            with open(path, "wb") as f:
                self.figure().savefig(f, format="png", dpi=110)
                f.flush()
                os.fsync(f.fileno())

        writers = {self.FILES["log"]: write_log, self.FILES["summary"]: lambda path: write_json(path, self.summary())}
        if figure:
            writers[self.FILES["figure"]] = write_figure
        paths = write_set(out_dir, writers, self.FILES.values())
        return {key: paths[name] for key, name in self.FILES.items() if name in paths}


def _plain(value: Any) -> Any:
    """numpy scalars/arrays -> Python numbers/lists (for JSON)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value
