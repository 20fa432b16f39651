"""Shared helpers for the Python tests (they import the installed dcmpc package)."""
import os
import subprocess
import sys
import textwrap

import pytest


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", default=False,
                     help="also run the tests marked slow (or set DCMPC_SLOW_TESTS=1)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow") or os.environ.get("DCMPC_SLOW_TESTS") == "1":
        return
    skip = pytest.mark.skip(reason="slow: run with --run-slow or DCMPC_SLOW_TESTS=1")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def run_cli(*args, cwd=None, timeout=120):
    """Run ``python -m dcmpc ARGS``; returns the CompletedProcess (text mode)."""
    return subprocess.run([sys.executable, "-m", "dcmpc", *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture
def write(tmp_path):
    """write(name, text) -> path of a dedented file in tmp_path."""

    def _write(name, text):
        path = tmp_path / name
        path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
        return str(path)

    return _write


@pytest.fixture
def push_csv(write):
    """A 0.05 s triangular forward push peaking at 400 N (10 N s)."""
    return write("push.csv", """
        time,fx,fy
        0.0,0,0
        0.025,400,0
        0.05,0,0
    """)


def console_script():
    """Path of the ``dcmpc`` console script next to the interpreter, or None."""
    path = os.path.join(os.path.dirname(sys.executable), "dcmpc")
    return path if os.path.exists(path) else None
