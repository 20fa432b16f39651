"""``dcmpc reproduce``: the paper's Sec. IV-V results, the ceiling and the strategy attribution."""
from .run import reproduce

__all__ = ["reproduce"]
