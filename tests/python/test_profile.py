"""CSV force-profile reader."""
import pytest

from dcmpc import ScenarioError
from dcmpc.profile import read_profile


def test_reads_a_profile_with_bom_blank_lines_and_spaces(write):
    path = write("p.csv", "\ufeffTime, Fx, Fy\n0, 0, 0\n\n0.01, 100.5, -20\n0.02, 0, 0\n")
    p = read_profile(path)
    assert p.time == (0.0, 0.01, 0.02) and p.fx == (0.0, 100.5, 0.0) and p.fy == (0.0, -20.0, 0.0)
    assert p.peak() == pytest.approx((100.5**2 + 20**2) ** 0.5)


@pytest.mark.parametrize("text, expected", [
    ("", "empty file"),
    ("t,fx,fy\n0,0,0\n1,0,0\n", "row 1: header must be time,fx,fy"),
    ("time,fx,fy\n0,0,0\n", "at least 2 data rows"),
    ("time,fx,fy\n0,0,0\n0.01,abc,0\n", "row 3: fx must be a number, got 'abc'"),
    ("time,fx,fy\n0,0,0\n0.01,nan,0\n", "row 3: fx must be finite"),
    ("time,fx,fy\n0,0,0\n0.01,0\n", "row 3: expected 3 values"),
    ("time,fx,fy\n0,0,0\n0.02,1,0\n0.01,0,0\n", "row 4: times must be strictly increasing"),
    ("time,fx,fy\n0,0,0\n0,1,0\n", "row 3: times must be strictly increasing"),
    ("time,fx,fy\n-0.01,0,0\n0.01,0,0\n", "row 2: time must be in [0, 60] s"),
    ("time,fx,fy\n0,0,0\n0.01,2e5,0\n", "row 3: force magnitude must be <= 1e5 N"),
])
def test_bad_profiles_name_the_file_and_row(write, text, expected):
    path = write("bad.csv", text)
    with pytest.raises(ScenarioError) as info:
        read_profile(path)
    assert info.value.key == "push.profile"
    assert path in str(info.value) and expected in str(info.value)


def test_missing_profile(tmp_path):
    with pytest.raises(ScenarioError, match="push.profile: file not found"):
        read_profile(str(tmp_path / "none.csv"))


def test_comment_lines_are_skipped(write):
    p = read_profile(write("c.csv", """
        # a comment before the header
        time,fx,fy
        # and one between rows
        0.0,0,0
        0.1,10,0
    """))
    assert p.time == (0.0, 0.1) and p.fx == (0.0, 10.0)


def test_the_packaged_fig8_profile():
    from dcmpc.presets.profiles import fig8_profile_path

    p = read_profile(fig8_profile_path())
    assert p.peak() == pytest.approx(348.1, abs=1e-9)  # paper Sec. V
    assert p.time[0] == 0.0 and p.time[-1] == pytest.approx(0.174)
    assert p.fx[0] == 0.0 and p.fx[-1] == 0.0 and all(y == 0.0 for y in p.fy)
    assert p.impulse()[0] == pytest.approx(16.8, abs=0.01)  # paper Fig. 7: 16.8 N s
    i_peak = max(range(len(p.fx)), key=p.fx.__getitem__)
    assert p.time[i_peak] < 0.05  # fast rise, long tail
