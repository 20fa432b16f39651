"""Property-based fuzzing (Hypothesis) of the TOML scenario parser and the CSV force-profile parser:
random and mutated text (and random tables through the Python API) give a valid Scenario /
ForceProfile or a one-line ScenarioError, never another exception or a hang.

By default each property runs a small number of examples (part of the normal test suite);
``DCMPC_FUZZ_SECONDS=S`` (``scripts/fuzz S``) runs each property repeatedly for about S seconds
and prints the number of examples."""
import math
import os
import time

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from dcmpc import ScenarioError, load_scenario  # noqa: E402
from dcmpc.controllers import get as controller_type  # noqa: E402
from dcmpc.profile import read_profile  # noqa: E402
from dcmpc.schema import FAULTS, GAIT, PUSH, ROBOT, SIMULATION  # noqa: E402

CAMPAIGN = float(os.environ.get("DCMPC_FUZZ_SECONDS", "0"))
SETTINGS = settings(max_examples=25, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck), derandomize=False)

# ---------------------------------------------------------------------------------- strategies
TABLE_KEYS = {
    "robot": list(ROBOT.fields) + ["torso"], "gait": list(GAIT.fields), "push": list(PUSH.fields),
    "simulation": list(SIMULATION.fields), "faults": list(FAULTS.fields),
    "controller": sorted(set(controller_type("nmpc").names()) | set(controller_type("baseline").names())
                         | set(controller_type("ankle").names())),
}
TORSO_KEYS = list(ROBOT.subtables["torso"].fields)
WORDS = sorted({k for keys in TABLE_KEYS.values() for k in keys} | set(TORSO_KEYS) | set(TABLE_KEYS)
               | {"nmpc", "ankle", "none", "baseline", "flat-foot", "point-foot", "nan", "stale", "qp_failure",
                  "overrun", "left", "right", "riccati", "proxqp", "reference", "consistent", "weights", "limits"})


def mutated(word):
    """A key with a typo now and then."""
    return st.one_of(st.just(word), st.just(word), st.just(word),
                     st.builds(lambda i, c: word[:i] + c + word[i + 1:], st.integers(0, max(0, len(word) - 1)),
                               st.sampled_from("abcdefghijklmnopqrstuvwxyz_.")))


numbers = st.one_of(st.integers(-10**20, 10**20), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0, 1, 2, 8, 0.0, 0.05, 0.7, 1e-4, 1e4, 1e9, -1.0, 470.0]))
scalars = st.one_of(numbers, st.booleans(), st.sampled_from(WORDS), st.text(max_size=12))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                     st.dictionaries(st.sampled_from(WORDS), inner, max_size=3)),
                      max_leaves=8)


@st.composite
def tables(draw):
    raw = {}
    for name in draw(st.lists(st.sampled_from(list(TABLE_KEYS) + ["gaiy", "extra"]), max_size=5, unique=True)):
        keys = TABLE_KEYS.get(name, WORDS)
        table = {}
        for key in draw(st.lists(st.sampled_from(keys), max_size=6, unique=True)):
            key = draw(mutated(key))
            if key == "torso":
                table[key] = {draw(mutated(k)): draw(values) for k in draw(st.lists(st.sampled_from(TORSO_KEYS),
                                                                                    max_size=3, unique=True))}
            elif key in ("type", "controller_type"):
                table[key] = draw(st.sampled_from(["nmpc", "ankle", "none", "baseline", "nmcp", 3]))
            elif key == "profile":
                table[key] = draw(st.sampled_from(["push.csv", "missing.csv", "", "."]))
            else:
                table[key] = draw(values)
        raw[draw(mutated(name))] = table if draw(st.integers(0, 9)) else draw(values)
    return raw


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f'"{k}" = {toml_value(x)}' for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_text(raw):
    lines = []
    for name, table in raw.items():
        if isinstance(table, dict):
            lines.append(f'["{name}"]')
            lines += [f'"{k}" = {toml_value(v)}' for k, v in table.items()]
        else:
            lines.insert(0, f'"{name}" = {toml_value(table)}')
    return "\n".join(lines) + "\n"


@st.composite
def mutated_text(draw, base):
    """Text with a few random deletions, insertions and duplications."""
    text = base
    for _ in range(draw(st.integers(0, 4))):
        i = draw(st.integers(0, len(text)))
        op = draw(st.integers(0, 2))
        if op == 0:
            text = text[:i] + text[i + draw(st.integers(1, 5)):]
        elif op == 1:
            text = text[:i] + draw(st.text(alphabet="[]=\",.#\n 0123456789-+eEnaifINF{}'\\\t\x00é", max_size=6)) + text[i:]
        else:
            text = text[:i] + text[max(0, i - 10):i] + text[i:]
    return text


CSV_TEXT = "time,fx,fy\n0,0,0\n0.025,400,0\n0.05,0,0\n"
csv_texts = st.one_of(
    mutated_text(CSV_TEXT),
    st.builds(lambda rows: "time,fx,fy\n" + "\n".join(",".join(map(str, r)) for r in rows),
              st.lists(st.lists(st.one_of(numbers, st.text(alphabet="0123456789.e-nanif ", max_size=5)),
                                min_size=0, max_size=4), max_size=6)),
    st.text(max_size=80),
)


# ---------------------------------------------------------------------------------- the checks
def _campaign(prop, name):
    """Run a Hypothesis property once (normal suite) or repeatedly for CAMPAIGN seconds."""
    count = [0]

    def run():
        prop(count)

    start = time.monotonic()
    run()
    while CAMPAIGN and time.monotonic() - start < CAMPAIGN:
        run()
    if CAMPAIGN:
        print(f"\n[ fuzz ] {name}: {count[0]} examples in {time.monotonic() - start:.0f} s")
    return count[0]


def _load_or_error(source, **kw):
    try:
        sc = load_scenario(source, **kw)
    except ScenarioError as exc:
        assert str(exc) and "\n" not in str(exc)
        return None
    # a valid scenario round-trips and builds its C++ objects
    again = load_scenario(sc.to_dict())  # the profile path is absolute in to_dict()
    assert again.to_dict() == sc.to_dict()
    sc.core_parameters()
    return sc


def test_toml_scenarios_parse_or_raise_scenario_error(tmp_path):
    (tmp_path / "push.csv").write_text(CSV_TEXT)

    @SETTINGS
    @given(st.one_of(tables().map(toml_text), tables().map(toml_text).flatmap(mutated_text)))
    def prop(count, text):
        count[0] += 1
        path = tmp_path / "s.toml"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        _load_or_error(str(path))

    assert _campaign(prop, "toml_text") > 0


def test_scenario_tables_parse_or_raise_scenario_error(tmp_path):
    (tmp_path / "push.csv").write_text(CSV_TEXT)

    @SETTINGS
    @given(tables())
    def prop(count, raw):
        count[0] += 1
        _load_or_error(raw, base_dir=str(tmp_path))

    assert _campaign(prop, "dict_tables") > 0


def test_csv_profiles_parse_or_raise_scenario_error(tmp_path):
    @SETTINGS
    @given(csv_texts)
    def prop(count, text):
        count[0] += 1
        path = tmp_path / "p.csv"
        path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
        try:
            prof = read_profile(str(path))
        except ScenarioError as exc:
            assert str(exc).startswith("push.profile: ") and "\n" not in str(exc)
            return
        assert len(prof.time) >= 2 and all(b > a for a, b in zip(prof.time, prof.time[1:]))
        assert all(math.isfinite(v) for v in prof.time + prof.fx + prof.fy)
        _load_or_error({"push": {"profile": str(path)}})

    assert _campaign(prop, "csv_text") > 0
