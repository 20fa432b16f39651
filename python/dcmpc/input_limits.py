"""Bounds on the size and shape of user input (not physical ranges: those are in :mod:`dcmpc.schema`).

Every file dcmpc reads on the user's behalf goes through :func:`read_regular_file`: it must be a
regular file (not a device such as ``/dev/zero``, a FIFO or a directory) of at most a stated size,
and it is read with that cap in force (a file that grows while it is read is cut off and refused).
Parsed tables and dicts are checked for nesting depth (:func:`check_nesting`) before anything
recursive touches them, and every user string echoed in an error message is shortened
(:func:`shorten`), so that no input makes an error line longer than a few hundred characters.

| input | limit |
|---|---|
| scenario TOML file | regular file, <= ``MAX_TOML_BYTES`` (1 MiB), tables/arrays nested <= ``MAX_NESTING`` (16) deep |
| force profile CSV | regular file, <= ``MAX_CSV_BYTES`` (16 MiB), <= ``MAX_CSV_ROWS`` (200,000) data rows |
| dict scenarios | nested <= ``MAX_NESTING`` deep; ``NMPC.solve`` problems: <= 3 deep |
| a path or text echoed in a message | <= ``ECHO_CHARS`` (200) characters (head ... tail, with the full length) |
"""
from __future__ import annotations

import os
import stat
from typing import Any, Mapping

from .errors import ScenarioError

MAX_TOML_BYTES = 1 << 20
MAX_CSV_BYTES = 16 << 20
MAX_CSV_ROWS = 200_000
MAX_NESTING = 16
ECHO_CHARS = 200


def shorten(text: Any, limit: int = ECHO_CHARS) -> str:
    """``text`` as it may appear in a message: at most ``limit`` characters, the middle elided
    (``"/very/long/pa...me.toml (5000000 characters)"``)."""
    text = str(text)
    if len(text) <= limit:
        return text
    keep = max(8, limit - 30)
    return f"{text[:keep // 2]}...{text[-(keep - keep // 2):]} ({len(text)} characters)"


def _human(n: int) -> str:
    return f"{n / (1 << 20):g} MiB" if n >= 1 << 20 else f"{n} bytes"


def read_regular_file(path: str, key: str, max_bytes: int, what: str) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``; else ScenarioError(key) naming the file.

    ``what`` names the expected content in messages (``"TOML file"``, ``"CSV file"``).
    """
    shown = shorten(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise ScenarioError(key, f"file not found: {shown}") from None
    except IsADirectoryError:
        raise ScenarioError(key, f"is a directory, not a {what}: {shown}") from None
    except OSError as exc:
        raise ScenarioError(key, f"cannot read {shown}: {exc.strerror or type(exc).__name__}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise ScenarioError(key, f"is a directory, not a {what}: {shown}")
        if not stat.S_ISREG(info.st_mode):
            raise ScenarioError(key, f"is not a regular file (a device, pipe or socket), not a {what}: {shown}")
        if info.st_size > max_bytes:
            raise ScenarioError(key, f"{shown} is {_human(info.st_size)}; a {what} may be at most {_human(max_bytes)}")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 16, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise ScenarioError(key, f"{shown} grew beyond {_human(max_bytes)} while being read; a {what} may be "
                                    f"at most {_human(max_bytes)}")
        return b"".join(chunks)
    except OSError as exc:
        raise ScenarioError(key, f"cannot read {shown}: {exc.strerror or type(exc).__name__}") from None
    finally:
        os.close(fd)


def nesting_depth(value: Any, limit: int = MAX_NESTING) -> int:
    """Depth of nested mappings/lists/tuples in ``value`` (a scalar is 0), counted without recursion
    and stopping as soon as the depth exceeds ``limit`` (then ``limit + 1`` is returned)."""
    deepest = 0
    stack = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, Mapping):
            children = item.values()
        elif isinstance(item, (list, tuple)):
            children = item
        else:
            continue
        depth += 1
        deepest = max(deepest, depth)
        if deepest > limit:
            return limit + 1
        stack.extend((child, depth) for child in children)
    return deepest


def check_nesting(value: Any, key: str, limit: int = MAX_NESTING, needed: str = "a scenario needs at most 4") -> None:
    """ScenarioError(key) when ``value`` nests tables/arrays more than ``limit`` deep (``needed``: how
    deep a valid value of this kind nests, said in the message)."""
    if nesting_depth(value, limit) > limit:
        raise ScenarioError(key, f"nested more than {limit} tables/arrays deep ({needed})")
