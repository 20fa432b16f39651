"""atheris (libFuzzer for Python) harness of the TOML scenario parser and the CSV force-profile parser.

The first byte picks the target: even -> the rest is a TOML scenario file (``load_scenario(path)``;
a ``push.profile`` may name ``p.csv``, a valid profile next to it), odd -> the rest is a CSV force
profile (``read_profile``). Allowed outcomes: a Scenario / ForceProfile, or a one-line
``ScenarioError``. Any other exception is a finding (atheris prints it and writes crash-*).

    python fuzz/fuzz_parsers.py -max_total_time=60 build/fuzz/corpus/parsers fuzz/seeds/parsers
(``scripts/fuzz`` runs it; needs ``pip install atheris`` and dcmpc importable.)
"""
import os
import sys
import tempfile

import atheris

with atheris.instrument_imports(include=["dcmpc", "tomllib", "csv"]):
    from dcmpc import ScenarioError, load_scenario
    from dcmpc.profile import read_profile

WORK = tempfile.mkdtemp(prefix="dcmpc-fuzz-")
TOML = os.path.join(WORK, "s.toml")
CSV = os.path.join(WORK, "c.csv")
with open(os.path.join(WORK, "p.csv"), "w") as f:
    f.write("time,fx,fy\n0,0,0\n0.025,400,0\n0.05,0,0\n")


def check_error(exc):
    message = str(exc)
    if not message or "\n" in message:
        raise AssertionError(f"ScenarioError must be one non-empty line, got {message!r}")


def TestOneInput(data: bytes):
    if not data:
        return
    body = data[1:]
    if data[0] % 2 == 0:
        with open(TOML, "wb") as f:
            f.write(body)
        try:
            sc = load_scenario(TOML)
        except ScenarioError as exc:
            check_error(exc)
            return
        sc.core_parameters()
        if load_scenario(sc.to_dict()).to_dict() != sc.to_dict():
            raise AssertionError("a valid scenario does not round-trip")
    else:
        with open(CSV, "wb") as f:
            f.write(body)
        try:
            prof = read_profile(CSV)
        except ScenarioError as exc:
            check_error(exc)
            return
        if len(prof.time) < 2 or any(b <= a for a, b in zip(prof.time, prof.time[1:])):
            raise AssertionError("accepted profile breaks its rules")


if __name__ == "__main__":
    atheris.Setup(sys.argv, TestOneInput)
    atheris.Fuzz()
