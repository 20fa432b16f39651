"""dcmpc: real-time push-recovery NMPC for bipedal robots (Python layer)."""
from . import _core  # noqa: F401

__version__ = "0.1.0"
