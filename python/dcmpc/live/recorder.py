"""``dcmpc live --rerun FILE.rrd``: the live session as a Rerun recording, written while it runs.

Channels (``signals/<name>``, one sample per tick): every field of the walker's target row
(``_core.Walker.target_names``: DCM, its reference and error, CMP, ZMP, footholds, feet, commands, status,
solve time, ...; NaN while standing), ``push_force_x/y`` [N], ``com_x/y/z`` [m], ``dcm_error_norm`` [m],
``active_controller`` (0 nmpc, 1 baseline, 2 ankle). The rows are sent in batches of ``BATCH`` ticks. The
scene (``world/...``, as :mod:`dcmpc.recording_rerun`) at 50 Hz; events (push, recovery, fall, switch) as
text log lines under ``events``.
"""
from __future__ import annotations

import numpy as np

from ..recording_rerun import SceneLogger

BATCH = 500
SCENE_EVERY = 20  # ticks


class LiveRecorder:
    def __init__(self, path: str, session) -> None:
        self.logger = SceneLogger(path, "dcmpc-live")
        self.channels = list(session.names) + ["push_force_x", "push_force_y", "com_x", "com_y", "com_z",
                                                "dcm_error_norm", "active_controller"]
        self.buf = np.full((BATCH, len(self.channels)), np.nan)
        self.times = np.zeros(BATCH)
        self.n = 0
        self.count = 0
        self.path = path
        self._events = 0
        self.session = session

    def tick(self, s) -> None:
        r = self.buf[self.n]
        k = len(s.names)
        r[:k] = s.row
        push = s.push_force(s.time - s.settings.tick)
        com = s.plant.com()
        r[k:k + 2] = push
        r[k + 2:k + 5] = com
        r[k + 5] = s.dcm_error
        r[k + 6] = s.switch.active
        self.times[self.n] = s.time - s.settings.tick
        self.n += 1
        if self.n == BATCH:
            self.flush()
        if self.count % SCENE_EVERY == 0:
            tg = s.targets
            dcm, _, _ = s.plant.measure()
            self.logger.frame(s.time, com, dcm, tg.cmp, tg.zmp, tg.left, tg.right, s.push_force(s.time))
            if s.walker is not None and self.count % (10 * SCENE_EVERY) == 0:
                fh = s.walker.footholds()
                self.logger.rec.set_time("time", duration=float(s.time))
                self.logger.footholds(fh[max(s.walker.phase, 0):], None, static=False)
        self.count += 1
        self._drain(s)

    def _drain(self, s) -> None:
        while self._events < len(s.events):
            e = s.events[self._events]
            self.logger.rec.set_time("time", duration=float(e.time))
            self.logger.rec.log("events", self.logger.rr.TextLog(f"{e.kind}: {e.text}"))
            self._events += 1

    def flush(self) -> None:
        if self.n:
            self.logger.columns(self.times[:self.n], self.channels, self.buf[:self.n])
            self.buf[:] = np.nan
            self.n = 0

    def close(self) -> str:
        self.flush()
        self._drain(self.session)
        return self.logger.close()
