"""The sweep engine: append-only store, resume after a kill, same results for 1 and N workers."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from dcmpc.errors import ScenarioError
from dcmpc.sweep import Point, ResultStore, point_id, run_sweep


def ankle_points(forces=(0.0, 150.0, 300.0, 450.0)):
    """Cheap points: one ankle walk each (about 0.1 s)."""
    return [Point("walk", {"controller": "ankle", "force": f, "direction": [1.0, 0.0]}, f"ankle {f:.0f} N")
            for f in forces]


def canonical(path):
    store = ResultStore(str(path))
    store.load()
    return json.dumps(store.canonical(), sort_keys=True)


def test_point_id_is_stable_and_order_free():
    assert point_id("walk", {"a": 1, "b": [1, 2]}) == point_id("walk", {"b": [1, 2], "a": 1})
    assert point_id("walk", {"a": 1}) != point_id("walk", {"a": 2})
    assert point_id("walk", {"a": 1}) != point_id("max_push", {"a": 1})


def test_store_drops_a_torn_last_line_and_resume_truncates_it(tmp_path):
    path = tmp_path / "s.jsonl"
    with ResultStore(str(path)) as s:
        s.open(resume=False)
        s.append({"id": "a", "result": {"x": 1}})
        s.append({"id": "b", "result": {"x": 2}})
    with open(path, "ab") as f:
        f.write(b'{"id": "c", "resu')  # a kill in the middle of a write
    assert set(ResultStore(str(path)).load()) == {"a", "b"}
    with ResultStore(str(path)) as s:
        assert set(s.open(resume=True)) == {"a", "b"}
        s.append({"id": "c", "result": {"x": 3}})
    lines = path.read_text().splitlines()
    assert [json.loads(line)["id"] for line in lines] == ["a", "b", "c"]  # the torn bytes are gone


def test_store_refuses_to_overwrite_without_resume_and_rejects_foreign_files(tmp_path):
    path = tmp_path / "s.jsonl"
    with ResultStore(str(path)) as s:
        s.open(resume=False)
        s.append({"id": "a", "result": {}})
    with pytest.raises(ScenarioError, match="--resume"):
        ResultStore(str(path)).open(resume=False)
    foreign = tmp_path / "f.jsonl"
    foreign.write_text("hello\n{\"id\": \"a\"}\n")
    with pytest.raises(ScenarioError, match="not a sweep record"):
        ResultStore(str(foreign)).load()


def test_in_process_sweep_records_each_point_once_and_resume_skips_them(tmp_path):
    path = tmp_path / "s.jsonl"
    lines = []
    first = run_sweep(ankle_points()[:2], str(path), workers=0, progress=lines.append)
    assert first.computed == 2 and first.skipped == 0 and not first.failed
    assert len(lines) == 2 and "[2/2]" in lines[-1]
    second = run_sweep(ankle_points(), str(path), workers=0, resume=True)
    assert second.computed == 2 and second.skipped == 2
    assert len(path.read_text().splitlines()) == 4
    outcomes = [second.result(p)["recovered"] for p in ankle_points()]
    assert outcomes[0] is True and outcomes[-1] is False  # 450 N is too much for the ankle-only walker


def test_a_failing_point_is_reported_and_not_stored(tmp_path):
    bad = Point("max_push", {"controller": "ankle", "direction": [0.0, 0.0]}, "zero direction")
    res = run_sweep([bad] + ankle_points()[:1], str(tmp_path / "s.jsonl"), workers=0)
    assert res.failed == [bad.id] and res.computed == 1
    assert bad.id not in ResultStore(str(tmp_path / "s.jsonl")).load()


def test_bad_arguments_name_the_field(tmp_path):
    with pytest.raises(ScenarioError, match="workers: must be an integer in \\[0, 256\\]"):
        run_sweep(ankle_points(), str(tmp_path / "s.jsonl"), workers=-1)
    with pytest.raises(ScenarioError, match="unknown sweep task"):
        run_sweep([Point("nope", {})], str(tmp_path / "s.jsonl"), workers=0)


def test_same_results_with_one_and_two_dask_workers(tmp_path):
    run_sweep(ankle_points(), str(tmp_path / "w1.jsonl"), workers=1)
    run_sweep(ankle_points(), str(tmp_path / "w2.jsonl"), workers=2)
    run_sweep(ankle_points(), str(tmp_path / "w0.jsonl"), workers=0)
    assert canonical(tmp_path / "w1.jsonl") == canonical(tmp_path / "w2.jsonl") == canonical(tmp_path / "w0.jsonl")


SCRIPT = textwrap.dedent("""
    import sys
    from dcmpc.sweep import Point, run_sweep

    def main():
        forces = [float(f) for f in range(0, 400, 25)]
        points = [Point("gated_task:gated_walk", {"controller": "ankle", "force": f, "direction": [1.0, 0.0]})
                  for f in forces]
        run_sweep(points, sys.argv[1], workers=int(sys.argv[2]), resume=sys.argv[3] == "resume")

    if __name__ == "__main__":
        main()
""")

# The sweep's point function (imported by the Dask workers through PYTHONPATH): the "walk" task,
# except that, while the gate file does not exist, a point that starts when the results file
# already holds KILL_AFTER records waits for the gate. So the killed run stops making progress
# after its first KILL_AFTER (at most KILL_AFTER + workers) records, whatever the machine's speed:
# the kill below comes after the n-th record is on disk and before the sweep could finish.
GATED_TASK = textwrap.dedent("""
    import os
    import time

    from dcmpc.sweep.tasks import walk_point

    def _records():
        try:
            with open(os.environ["SWEEP_RESULTS"], "rb") as f:
                return sum(1 for line in f if line.endswith(b"\\n"))
        except FileNotFoundError:
            return 0

    def gated_walk(params):
        gate = os.environ["SWEEP_GATE"]
        while not os.path.exists(gate) and _records() >= int(os.environ["KILL_AFTER"]):
            time.sleep(0.05)
        return walk_point(params)
""")


def test_killed_sweep_resumed_gives_the_uninterrupted_results(tmp_path):
    script, task = tmp_path / "sweep_script.py", tmp_path / "gated_task.py"
    script.write_text(SCRIPT)
    task.write_text(GATED_TASK)
    full, killed, gate = tmp_path / "full.jsonl", tmp_path / "killed.jsonl", tmp_path / "gate"
    kill_after, workers = 3, 2

    def env(results):
        pythonpath = os.pathsep.join(filter(None, [str(tmp_path), os.environ.get("PYTHONPATH")]))
        return dict(os.environ, PYTHONPATH=pythonpath, SWEEP_RESULTS=str(results), SWEEP_GATE=str(gate),
                    KILL_AFTER=str(kill_after))

    gate.touch()  # the uninterrupted reference run never waits
    subprocess.run([sys.executable, str(script), str(full), "0", "new"], check=True, timeout=300, env=env(full))
    gate.unlink()
    proc = subprocess.Popen([sys.executable, str(script), str(killed), str(workers), "new"], start_new_session=True,
                            env=env(killed))
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if killed.exists() and len(killed.read_bytes().splitlines()) >= kill_after:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the gated sweep ended on its own"
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its Dask workers, at once
    proc.wait()
    done_before = len(ResultStore(str(killed)).load())
    assert kill_after <= done_before <= kill_after + workers
    gate.touch()
    subprocess.run([sys.executable, str(script), str(killed), str(workers), "resume"], check=True, timeout=300,
                   env=env(killed))
    assert canonical(killed) == canonical(full)
    assert len(killed.read_bytes().splitlines()) == 16  # every point exactly once
