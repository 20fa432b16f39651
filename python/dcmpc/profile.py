"""CSV force profiles: ``time,fx,fy`` with time in s since the push began and forces in N.

Rules: the header is exactly ``time,fx,fy`` (case and spaces ignored); at least two data rows;
every value a finite number; times in [0, 60] s and strictly increasing; |force| <= 1e5 N. Blank
lines and comment lines (first non-blank character ``#``, e.g. a header describing the profile)
are skipped. The C++ side interpolates linearly between samples and applies zero force
before the first and after the last sample. Errors name the file and the row (spreadsheet
numbering: the header is row 1).
"""
from __future__ import annotations

import csv
import io
import math
import os
import re
from dataclasses import dataclass
from typing import Tuple

from .errors import ScenarioError
from .fields import fmt_number
from .input_limits import MAX_CSV_BYTES, MAX_CSV_ROWS, read_regular_file, shorten
from .schema import PUSH_FORCE_MAX

HEADER = ("time", "fx", "fy")
MAX_TIME = 60.0  # s, C++ disturbance.cpp
KEY = "push.profile"


@dataclass(frozen=True)
class ForceProfile:
    """Samples of a push force profile.

    Attributes:
        path: absolute path of the CSV file.
        time: sample times since the push began [s], strictly increasing.
        fx, fy: force samples [N].
    """

    path: str
    time: Tuple[float, ...]
    fx: Tuple[float, ...]
    fy: Tuple[float, ...]

    def impulse(self) -> Tuple[float, float]:
        """Trapezoidal impulse of the profile [N s] (the C++ loop samples it per tick)."""
        ix = iy = 0.0
        for i in range(1, len(self.time)):
            dt = self.time[i] - self.time[i - 1]
            ix += 0.5 * dt * (self.fx[i] + self.fx[i - 1])
            iy += 0.5 * dt * (self.fy[i] + self.fy[i - 1])
        return ix, iy

    def peak(self) -> float:
        """Largest force magnitude [N]."""
        return max(math.hypot(x, y) for x, y in zip(self.fx, self.fy))


#: a decimal number as a CSV cell may hold it (Python's float() also takes "1_000", which is not a
#: number in a CSV file); nan/inf are matched so that the message can say "must be finite"
NUMBER = _NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?(nan|inf|infinity)", re.IGNORECASE)


def _number(text: str, what: str, where: str) -> float:
    cell = text.strip()
    if not _NUMBER.fullmatch(cell):
        raise ScenarioError(KEY, f"{where}: {what} must be a number, got {shorten(cell)!r}")
    value = float(cell)
    if not math.isfinite(value):
        raise ScenarioError(KEY, f"{where}: {what} must be finite, got {shorten(cell)!r}")
    return value


def read_profile(path: str) -> ForceProfile:
    """Read and validate a force profile CSV; raises ScenarioError (key ``push.profile``)."""
    path = os.path.abspath(os.path.expanduser(path))
    data = read_regular_file(path, KEY, MAX_CSV_BYTES, "CSV file")
    shown = shorten(path)  # the path as messages show it
    try:
        rows = list(csv.reader(io.StringIO(data.decode("utf-8-sig"), newline="")))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ScenarioError(KEY, f"cannot read {shown}: {exc}") from None
    if len(rows) > MAX_CSV_ROWS + 1:
        raise ScenarioError(KEY, f"{shown}: {len(rows) - 1} data rows below the header; a force profile may have "
                                 f"at most {MAX_CSV_ROWS} rows")

    numbered = [(i + 1, r) for i, r in enumerate(rows)
                if any(c.strip() for c in r) and not ",".join(r).lstrip().startswith("#")]
    if not numbered:
        raise ScenarioError(KEY, f"{shown}: empty file; expected the header time,fx,fy and at least 2 rows")
    row_no, header = numbered[0]
    if tuple(c.strip().lower() for c in header) != HEADER:
        raise ScenarioError(KEY, f"{shown} row {row_no}: header must be time,fx,fy (s, N, N), "
                            f"got {shorten(','.join(header))!r}")
    data = numbered[1:]
    if len(data) < 2:
        raise ScenarioError(KEY, f"{shown}: needs at least 2 data rows after the header, got {len(data)}")

    t, fx, fy = [], [], []
    for row_no, row in data:
        where = f"{shown} row {row_no}"
        if len(row) != 3:
            raise ScenarioError(KEY, f"{where}: expected 3 values time,fx,fy, got {len(row)}")
        ti = _number(row[0], "time", where)
        xi = _number(row[1], "fx", where)
        yi = _number(row[2], "fy", where)
        if not 0.0 <= ti <= MAX_TIME:
            raise ScenarioError(KEY, f"{where}: time must be in [0, {MAX_TIME:g}] s, got {ti!r}")
        if t and ti <= t[-1]:
            raise ScenarioError(KEY, f"{where}: times must be strictly increasing, got {ti!r} after {t[-1]!r} s")
        if math.hypot(xi, yi) > PUSH_FORCE_MAX:
            raise ScenarioError(KEY, f"{where}: force magnitude must be <= {fmt_number(PUSH_FORCE_MAX)} N, "
                                f"got {math.hypot(xi, yi):g}")
        t.append(ti)
        fx.append(xi)
        fy.append(yi)
    return ForceProfile(path, tuple(t), tuple(fx), tuple(fy))
