"""Rerun recordings of a walk: ``write_rerun(result, "walk.rrd")``, opened with ``rerun walk.rrd``.

Needs the ``[rerun]`` extra (``rerun-sdk``, pinned to :data:`RERUN_SDK_VERSION`: an .rrd file is
tied to the SDK version that wrote it; ``rerun rrd migrate`` upgrades old files).

What a recording holds (timeline ``time``: the walk time [s]):

* ``signals/<channel>``: every logged channel of the walk as a scalar time series (the LIPFM
  channels, and for a full-body walk its own: foot forces, measured ZMP, QP time, ...), one sample
  per control tick, in the channel's SI unit (``Result`` docs);
* ``world/...``: the 3-D scene at ``scene_rate`` [Hz]: ``com`` (height: the log's ``com_z``, else
  the LIPFM's constant COM height), ``dcm``, ``cmp`` and ``zmp`` on the floor, ``feet`` (left,
  right: the walker's foot points), ``push`` (an arrow at the COM, ``push_scale`` m per N, only
  while a push acts), and, static, ``footholds/adapted`` and ``footholds/nominal`` (the plan's
  reference ZMP per phase, world frame);
* ``summary``: the walk summary as a text document (JSON).

| parameter    | unit  | default | range        | meaning                                     |
|--------------|-------|---------|--------------|---------------------------------------------|
| scene_rate   | Hz    | 50      | [1, 1000]    | 3-D scene samples per second of walk        |
| push_scale   | m/N   | 0.002   | (0, 1]       | length of the push arrow per newton         |
"""
from __future__ import annotations

import json
import os
from typing import Any, Dict, Iterable, Optional, Sequence

import numpy as np

RERUN_SDK_VERSION = "0.47.0"  # pyproject.toml's [rerun] extra pins the same
MISSING_HINT = (f"Rerun recordings need the rerun extra: pip install 'dcmpc[rerun]' (rerun-sdk=={RERUN_SDK_VERSION})")
SCENE_ENTITIES = ("world/com", "world/dcm", "world/cmp", "world/zmp", "world/feet", "world/push",
                  "world/footholds/adapted", "world/footholds/nominal")


def available() -> bool:
    try:
        import rerun  # noqa: F401
    except ImportError:
        return False
    return True


def _rerun():
    try:
        import rerun as rr
    except ImportError as exc:
        raise ImportError(MISSING_HINT) from exc
    return rr


def signal_entity(channel: str) -> str:
    return f"signals/{channel}"


def _check(name: str, value: float, lo: float, hi: float, lo_open: bool = False) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value) and \
        (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        raise ValueError(f"{name}: must be in {'(' if lo_open else '['}{lo}, {hi}], got {value!r}")


class SceneLogger:
    """Logs scene frames and scalars to one recording stream (shared by :func:`write_rerun` and the live mode)."""

    def __init__(self, path: str, application_id: str = "dcmpc", push_scale: float = 0.002):
        _check("push_scale", push_scale, 0.0, 1.0, lo_open=True)
        rr = _rerun()
        self.rr = rr
        self.path = path
        self.push_scale = float(push_scale)
        self.rec = rr.RecordingStream(application_id)
        directory = os.path.dirname(os.path.abspath(path))
        os.makedirs(directory, exist_ok=True)
        self.rec.save(path)
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def footholds(self, adapted: np.ndarray, nominal: Optional[np.ndarray] = None, static: bool = True) -> None:
        rr = self.rr
        for name, fh, color in (("adapted", adapted, (255, 140, 0)), ("nominal", nominal, (120, 120, 120))):
            if fh is None or len(fh) == 0:
                continue
            pts = np.c_[np.asarray(fh, dtype=float)[:, :2], np.zeros(len(fh))]
            self.rec.log(f"world/footholds/{name}", rr.Points3D(pts, radii=0.02, colors=color), static=static)

    def frame(self, t: float, com: Sequence[float], dcm: Sequence[float], cmp: Sequence[float],
              zmp: Sequence[float], left: Sequence[float], right: Sequence[float], push: Sequence[float]) -> None:
        """One scene sample at walk time t [s]: COM (x, y, z), DCM/CMP/ZMP (x, y), feet (x, y, z), push (fx, fy) [N]."""
        rr, rec = self.rr, self.rec
        rec.set_time("time", duration=float(t))
        rec.log("world/com", rr.Points3D([com], radii=0.03, colors=(30, 144, 255), labels=["COM"]))
        rec.log("world/dcm", rr.Points3D([(dcm[0], dcm[1], 0.0)], radii=0.025, colors=(220, 20, 60), labels=["DCM"]))
        rec.log("world/cmp", rr.Points3D([(cmp[0], cmp[1], 0.0)], radii=0.02, colors=(50, 205, 50), labels=["CMP"]))
        rec.log("world/zmp", rr.Points3D([(zmp[0], zmp[1], 0.0)], radii=0.015, colors=(255, 215, 0), labels=["ZMP"]))
        rec.log("world/feet", rr.Points3D([left, right], radii=0.03, colors=[(0, 0, 200), (200, 0, 0)],
                                         labels=["left", "right"]))
        f = np.array((push[0], push[1], 0.0)) * self.push_scale
        if np.any(np.abs(f) > 0):
            rec.log("world/push", rr.Arrows3D(vectors=[f], origins=[com], colors=(255, 0, 255), radii=0.01))
        else:
            rec.log("world/push", rr.Clear(recursive=False))

    def scalars(self, t: float, values: Dict[str, float]) -> None:
        self.rec.set_time("time", duration=float(t))
        for name, v in values.items():
            self.rec.log(signal_entity(name), self.rr.Scalars(float(v)))

    def columns(self, t: np.ndarray, channels: Iterable[str], log: np.ndarray) -> None:
        """Every channel of a log matrix (rows: ticks) as a time series, in one batch per channel."""
        rr = self.rr
        times = rr.TimeColumn("time", duration=np.asarray(t, dtype=float))
        for i, name in enumerate(channels):
            rr.send_columns(signal_entity(name), indexes=[times], columns=rr.Scalars.columns(scalars=log[:, i]),
                            recording=self.rec)

    def text(self, entity: str, body: str) -> None:
        self.rec.log(entity, self.rr.TextDocument(body, media_type=self.rr.MediaType.MARKDOWN), static=True)

    def close(self) -> str:
        self.rec.flush()
        self.rec.disconnect()
        return self.path


def _col(result, name: str, default=None) -> Optional[np.ndarray]:
    return result.signals[name] if name in result.signals else default


def write_rerun(result: Any, path: str, scene_rate: float = 50.0, push_scale: float = 0.002,
                application_id: str = "dcmpc") -> str:
    """Write the walk ``result`` (a :class:`~dcmpc.result.Result`) to the Rerun file ``path``; returns ``path``."""
    _check("scene_rate", scene_rate, 1.0, 1000.0)
    log = result.log
    t = result.t
    lg = SceneLogger(path, application_id, push_scale)
    lg.columns(t, result.channels, log)
    lg.footholds(result.footholds, result.nominal_footholds)
    n = len(t)
    if n:
        z = _col(result, "com_z")
        zc = float(result.scenario.robot.get("com_height", 0.8)) if hasattr(result.scenario, "robot") else 0.8
        dt = float(t[1] - t[0]) if n > 1 else 1.0
        every = max(1, int(round(1.0 / (scene_rate * dt))))
        s = result.signals
        for k in range(0, n, every):
            com = (s["com_x"][k], s["com_y"][k], z[k] if z is not None else zc)
            lg.frame(t[k], com, (s["dcm_x"][k], s["dcm_y"][k]), (s["cmp_x"][k], s["cmp_y"][k]),
                     (s["zmp_x"][k], s["zmp_y"][k]), (s["left_foot_x"][k], s["left_foot_y"][k], s["left_foot_z"][k]),
                     (s["right_foot_x"][k], s["right_foot_y"][k], s["right_foot_z"][k]),
                     (s["push_force_x"][k], s["push_force_y"][k]))
    lg.text("summary", "```json\n" + json.dumps(result.summary() if callable(getattr(result, "summary", None))
                                               else result.core_summary, indent=1, default=str) + "\n```")
    return lg.close()
