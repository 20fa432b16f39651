"""The one exception type for bad user input (scenario files, dicts, CLI flags, CSV profiles)."""
from __future__ import annotations

from typing import Optional


class ScenarioError(ValueError):
    """Invalid scenario input. ``str(error)`` is one line: ``"<key>: <what is wrong>"``.

    Attributes:
        key: dotted scenario key the problem is about (``"gait.step_duration"``), or a file/flag
            name when the problem is not one key; may be None.
        reason: the message without the key prefix.
    """

    def __init__(self, key: Optional[str], reason: str):
        if key is not None:  # a user's key (an unknown one) may hold a newline or be huge: one short line
            key = " ".join(str(key).split())
            key = key if len(key) <= 200 else f"{key[:90]}...{key[-90:]} ({len(key)} characters)"
        self.key = key
        self.reason = " ".join(str(reason).split())  # always one line
        super().__init__(f"{key}: {self.reason}" if key else self.reason)

    @classmethod
    def from_message(cls, message: str) -> "ScenarioError":
        """From a ``"key: reason"`` message (as the C++ validators write them)."""
        key, sep, reason = str(message).partition(": ")
        if sep and key and " " not in key:
            return cls(key, reason)
        return cls(None, message)
