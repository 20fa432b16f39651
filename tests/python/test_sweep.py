"""The sweep engine: append-only store, resume after a kill, same results for 1 and N workers."""
import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from dcmpc.errors import ScenarioError
from dcmpc.sweep import Point, ResultStore, engine, folder_lock, point_id, repair, run_sweep, store

from conftest import run_cli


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


def rec(n, result=None):
    """A valid record of a (fake) walk point n."""
    params = {"force": float(n)}
    return {"id": point_id("walk", params), "task": "walk", "params": params, "result": result or {"x": n}}


def test_store_drops_a_torn_last_line_and_resume_truncates_it(tmp_path):
    path = tmp_path / "s.jsonl"
    with ResultStore(str(path)) as s:
        s.open(resume=False)
        s.append(rec(1))
        s.append(rec(2))
    with open(path, "ab") as f:
        f.write(b'{"id": "c", "resu')  # a kill in the middle of a write
    assert set(ResultStore(str(path)).load()) == {rec(1)["id"], rec(2)["id"]}
    with ResultStore(str(path)) as s:
        assert set(s.open(resume=True)) == {rec(1)["id"], rec(2)["id"]}
        s.append(rec(3))
    lines = path.read_text().splitlines()
    assert [json.loads(line)["id"] for line in lines] == [rec(n)["id"] for n in (1, 2, 3)]  # the torn bytes are gone


def test_store_refuses_to_overwrite_without_resume_and_rejects_foreign_files(tmp_path):
    path = tmp_path / "s.jsonl"
    with ResultStore(str(path)) as s:
        s.open(resume=False)
        s.append(rec(1))
    with pytest.raises(ScenarioError, match="--resume"):
        ResultStore(str(path)).open(resume=False)
    foreign = tmp_path / "f.jsonl"
    foreign.write_text("hello\n{\"id\": \"a\"}\n")
    with pytest.raises(ScenarioError, match="line 1 is not JSON .*--repair"):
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


# ---------------------------------------------------------------------------- damaged files
def write_lines(path, lines):
    path.write_bytes(b"".join(line if isinstance(line, bytes) else (json.dumps(line) + "\n").encode()
                              for line in lines))


@pytest.mark.parametrize("bad, why", [
    (b'{"hello": 1}\n', "JSON without 'id', 'task', 'params', 'result'"),
    (b"[1, 2]\n", "JSON list, not a sweep record"),
    (b"garbage{\n", "not JSON"),
    (json.dumps({**rec(9), "id": "0123456789abcdef"}).encode() + b"\n", "id does not match"),
])
@pytest.mark.parametrize("where", ["last", "middle"])
def test_a_damaged_line_refuses_resume_and_repair_keeps_the_valid_records(tmp_path, bad, why, where):
    path = tmp_path / "s.jsonl"
    lines = [rec(1), rec(2), bad] if where == "last" else [rec(1), bad, rec(2)]
    write_lines(path, lines)
    before = path.read_bytes()
    for _ in range(2):  # refused, and the file left as it was (nothing appended after the bad line)
        with pytest.raises(ScenarioError, match=f"line {3 if where == 'last' else 2} is .*{why}.*holds 2 valid "
                                                 "records: rerun with --repair"):
            run_sweep(ankle_points()[:1], str(path), workers=0, resume=True)
        assert path.read_bytes() == before
    report = repair(str(path))
    assert report.kept == 2 and [n for n, _ in report.dropped] == [3 if where == "last" else 2]
    assert "kept 2 valid records, dropped 1 line (" in report.describe()
    assert (tmp_path / "s.jsonl.dropped").read_bytes() == bad  # nothing is lost
    assert [json.loads(x)["id"] for x in path.read_text().splitlines()] == [rec(1)["id"], rec(2)["id"]]
    res = run_sweep(ankle_points()[:1], str(path), workers=0, resume=True)  # it resumes
    assert res.computed == 1 and len(path.read_text().splitlines()) == 3


def test_repair_drops_duplicates_and_a_torn_tail_and_says_so(tmp_path):
    path = tmp_path / "s.jsonl"
    write_lines(path, [rec(1), rec(2), rec(1, {"x": "later copy"}), b'{"id": "torn'])
    report = repair(str(path))
    assert report.kept == 2 and report.torn_bytes == len(b'{"id": "torn')
    assert "line 3: a second record of point" in report.describe()
    assert ResultStore(str(path)).load()[rec(1)["id"]]["result"] == {"x": 1}  # the first record of an id is kept
    assert "nothing to repair (2 valid records)" in repair(str(path)).describe()


def test_repair_and_resume_at_the_cli(tmp_path):
    out = tmp_path / "soak"
    assert run_cli("soak", "--runs", "2", "--workers", "0", "--out", out, "--quiet").returncode in (0, 1)
    with open(out / "soak.jsonl", "ab") as f:
        f.write(b'{"not": "a record"}\n')
    proc = run_cli("soak", "--runs", "3", "--workers", "0", "--out", out, "--resume", "--quiet")
    assert proc.returncode == 2 and "line 3 is JSON without" in proc.stderr and "--repair" in proc.stderr
    proc = run_cli("soak", "--out", out, "--repair")
    assert proc.returncode == 0 and "kept 2 valid records, dropped 1 line (" in proc.stdout, proc.stdout
    proc = run_cli("soak", "--runs", "3", "--workers", "0", "--out", out, "--resume", "--quiet")
    assert proc.returncode in (0, 1) and json.loads(proc.stdout)["runs"] == 3, proc.stderr
    assert len((out / "soak.jsonl").read_text().splitlines()) == 3
    assert run_cli("reproduce", "--out", tmp_path / "none", "--repair").returncode == 2  # nothing to repair


# ---------------------------------------------------------------------------- the folder lock
LOCK_HOLDER = textwrap.dedent("""
    import sys, time
    from dcmpc.sweep import folder_lock
    with folder_lock(sys.argv[1]):
        print("locked", flush=True)
        time.sleep(120)
""")


def test_a_second_run_on_the_same_folder_is_refused_naming_the_holder_and_kill_9_releases_it(tmp_path):
    script = tmp_path / "hold.py"
    script.write_text(LOCK_HOLDER)
    folder = tmp_path / "out"
    folder.mkdir()
    holder = subprocess.Popen([sys.executable, str(script), str(folder)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(ScenarioError, match=rf"is in use by 'hold.py .*' \(pid {holder.pid} on .*choose another --out"):
            run_sweep(ankle_points()[:1], str(folder / "s.jsonl"), workers=0)
        proc = run_cli("soak", "--runs", "1", "--workers", "0", "--out", folder, "--resume", "--quiet")
        assert proc.returncode == 2 and f"pid {holder.pid}" in proc.stderr and "\n" not in proc.stderr.strip()
    finally:
        holder.kill()  # SIGKILL: the kernel releases the flock
        holder.wait()
    assert run_sweep(ankle_points()[:1], str(folder / "s.jsonl"), workers=0).computed == 1
    with folder_lock(str(folder)), folder_lock(str(folder)):  # re-entrant within one process
        pass


CONCURRENT = textwrap.dedent("""
    import sys
    from dcmpc.errors import ScenarioError
    from dcmpc.sweep import Point, run_sweep

    if __name__ == "__main__":
        points = [Point("walk", {"controller": "ankle", "force": float(f), "direction": [1.0, 0.0]}) for f in range(0, 300, 25)]
        try:
            run_sweep(points, sys.argv[1], workers=0, resume=True)
            print("ran")
        except ScenarioError as exc:
            print("refused:", exc)
""")


def test_concurrent_resumes_compute_every_point_once(tmp_path):
    script = tmp_path / "c.py"
    script.write_text(CONCURRENT)
    path = tmp_path / "out" / "s.jsonl"
    procs = [subprocess.Popen([sys.executable, str(script), str(path)], stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    assert sorted(o.split(":")[0].strip() for o in outs) == ["ran", "refused"], outs
    assert "is in use by" in [o for o in outs if o.startswith("refused")][0]
    lines = path.read_text().splitlines()
    assert len(lines) == len({json.loads(x)["id"] for x in lines}) == 12  # 12 ids, each once


# ---------------------------------------------------------------------------- fault injection: writes
def test_enospc_and_short_writes_during_a_sweep_then_resume_gives_the_uninterrupted_results(tmp_path, monkeypatch):
    points = ankle_points((0.0, 100.0, 200.0, 300.0, 400.0))
    run_sweep(points, str(tmp_path / "full" / "s.jsonl"), workers=0)
    written = {"lines": 0, "tail": 0}
    real_write = store.write

    def flaky(fd, data):  # every write returns short (at most 7 bytes); in the 3rd record the disk is full
        if written["lines"] >= 2 and written["tail"] > 20:
            raise OSError(errno.ENOSPC, "No space left on device")
        chunk = bytes(data[:7])
        n = real_write(fd, chunk)
        done = chunk[:n]
        written["lines"] += done.count(b"\n")
        written["tail"] = len(done) - done.rfind(b"\n") - 1 if b"\n" in done else written["tail"] + len(done)
        return n

    monkeypatch.setattr(store, "write", flaky)
    path = tmp_path / "faulty" / "s.jsonl"
    with pytest.raises(ScenarioError, match="out: cannot write .*No space left on device; the .* points finished "
                                            "before are saved: free space and rerun with --resume"):
        run_sweep(points, str(path), workers=0)
    saved = ResultStore(str(path)).load()  # whole records only: the torn one was cut back
    assert len(saved) == 2 and path.read_bytes().endswith(b"\n")  # 2 whole records, the 3rd cut back
    monkeypatch.setattr(store, "write", real_write)
    run_sweep(points, str(path), workers=0, resume=True)
    assert canonical(path) == canonical(tmp_path / "full" / "s.jsonl")
    assert len(path.read_text().splitlines()) == len(points)


def test_a_write_that_fails_at_the_cli_is_a_clean_exit(tmp_path, monkeypatch, capsys):
    from dcmpc import cli

    real_write = store.write
    count = {"n": 0}

    def full_after_one_record(fd, data):
        count["n"] += 1
        if count["n"] > 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(store, "write", full_after_one_record)
    code = cli.main(["soak", "--runs", "4", "--workers", "0", "--out", str(tmp_path / "s"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "No space left on device" in err and "\n" not in err and "Traceback" not in err, err
    assert len((tmp_path / "s" / "soak.jsonl").read_text().splitlines()) == 1


# ---------------------------------------------------------------------------- the distributed engine
def test_a_scheduler_that_never_answers_fails_within_the_bound_and_leaves_nothing(tmp_path):
    server = subprocess.Popen([sys.executable, "-m", "http.server", "0", "--bind", "127.0.0.1"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        port = int(server.stdout.readline().split("port ")[1].split()[0])
        for command in ("soak", "reproduce"):
            out = tmp_path / command
            start = time.monotonic()
            proc = run_cli(command, "--scheduler", f"tcp://127.0.0.1:{port}", "--out", out, "--quiet", timeout=60)
            took = time.monotonic() - start
            assert proc.returncode == 2, proc.stderr
            assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in proc.stderr
            assert took < 30, took
            assert not out.exists()  # nothing left behind
    finally:
        server.kill()
        server.wait()


GARBAGE_SERVER = """
import socket, sys, threading, time
s = socket.socket(); s.bind(("127.0.0.1", 0)); s.listen(8)
print(s.getsockname()[1], flush=True)
def serve(c):
    c.sendall(b"HTTP/1.1 400 Bad Request\\r\\nContent-Length: 0\\r\\n\\r\\n"); time.sleep(60)
while True:
    c, _ = s.accept(); threading.Thread(target=serve, args=(c,), daemon=True).start()
"""


def test_a_listener_that_answers_another_protocol_is_named_as_not_a_scheduler(tmp_path):
    # it sends an HTTP reply at once; Dask reads its first 8 bytes as a frame length (EiB)
    server = subprocess.Popen([sys.executable, "-c", GARBAGE_SERVER], stdout=subprocess.PIPE, text=True)
    try:
        port = int(server.stdout.readline())
        out = tmp_path / "o"
        proc = run_cli("soak", "--runs", "2", "--scheduler", f"tcp://127.0.0.1:{port}", "--out", out, "--quiet",
                       timeout=60)
        assert proc.returncode == 2, proc.stderr
        assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}: it answered, but not as a Dask " \
               "scheduler" in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and "internal error" not in proc.stderr
        assert not out.exists()
    finally:
        server.kill()
        server.wait()


@pytest.mark.parametrize("command", ["soak", "reproduce"])
@pytest.mark.parametrize("argv, expected", [
    (["--workers", "1", "--scheduler", "tcp://127.0.0.1:1"], "workers: give workers or a scheduler, not both"),
    (["--resume", "--repair"], "--repair: cannot be combined with --resume"),
    (["--repair"], "repair: no results file to repair: "),
])
def test_conflicting_sweep_flags_and_a_repair_without_a_folder_are_exit_2(tmp_path, command, argv, expected):
    out = tmp_path / "o"
    proc = run_cli(command, *argv, "--out", out, "--quiet", timeout=60)
    assert proc.returncode == 2 and expected in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not out.exists()


def test_the_engine_refuses_workers_and_a_scheduler_together():
    with pytest.raises(ScenarioError, match="give workers or a scheduler, not both"):
        engine.Backend(workers=2, scheduler="tcp://127.0.0.1:1")


@pytest.mark.parametrize("address, expected", [
    ("not-a-url", "must be a Dask scheduler address tcp://host:port"),
    ("tcp://host:99999", "must be a Dask scheduler address"),
    ("tcp://127.0.0.1:1", "cannot reach the Dask scheduler at tcp://127.0.0.1:1"),
])
def test_bad_or_unreachable_scheduler_addresses_are_exit_2_and_leave_nothing(tmp_path, address, expected):
    out = tmp_path / "o"
    proc = run_cli("soak", "--runs", "2", "--scheduler", address, "--out", out, "--quiet", timeout=60)
    assert proc.returncode == 2 and expected in proc.stderr and "internal error" not in proc.stderr, proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("command", ["soak", "reproduce"])
@pytest.mark.parametrize("out, expected", [("", "--out: must be a folder path, got ''"),
                                           ("FILE/x", "not a folder"), ("/proc/dcmpc-x", "cannot write results to /proc/dcmpc-x")])
def test_unusable_out_folders_are_exit_2(tmp_path, command, out, expected):
    (tmp_path / "FILE").write_text("a file")
    proc = run_cli(command, "--workers", "0", "--out", out, "--quiet", cwd=tmp_path, timeout=60)
    assert proc.returncode == 2 and expected in proc.stderr and "internal error" not in proc.stderr, proc.stderr
    assert sorted(os.listdir(tmp_path)) == ["FILE"]  # soak --out '' wrote nothing into the working directory


@pytest.mark.parametrize("code, exit_code, text", [(errno.ENOSPC, 2, "error: cannot write or read"),
                                                   (errno.EBADF, 1, "internal error: OSError")])
def test_file_system_errors_are_exit_2_and_other_os_errors_internal(tmp_path, monkeypatch, capsys, code, exit_code,
                                                                     text):
    from dcmpc import atomic, cli

    def refuse(path, data):
        raise OSError(code, os.strerror(code), path)

    monkeypatch.setattr(atomic, "write_json", refuse)  # soak.json, after the sweep
    assert cli.main(["soak", "--runs", "2", "--workers", "0", "--out", str(tmp_path / "s"), "--quiet"]) == exit_code
    err = capsys.readouterr().err.strip()
    assert text in err and "\n" not in err and "Traceback" not in err, err
