"""The ``smcl`` command line, run as a subprocess the way a user runs it."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import time
from collections import Counter
from pathlib import Path

import pytest
from conftest import SHORT_MINUTES, SMCL, smcl_env
from rerun.chunk import RrdReader

from app import recording as R
from app.viewer import rerun_env, rerun_executable

STEPS = int(SHORT_MINUTES * 60 * 20)


def rows_by_path(path):
    rows = Counter()
    for chunk in RrdReader(path).stream():
        if not chunk.is_static:
            rows[chunk.entity_path] += chunk.num_rows
    return rows


def verify(path):
    done = subprocess.run([rerun_executable(), "rrd", "verify", str(path)], env=rerun_env(),
                          capture_output=True, text=True, timeout=120)
    return done.returncode, done.stdout + done.stderr


def smcl(*args, cwd, timeout=120):
    return subprocess.run([*SMCL, *args], cwd=cwd, env=smcl_env(), capture_output=True,
                          text=True, timeout=timeout)


# ---------------------------------------------------------------------------------------------
# processes and their listening sockets, from /proc


def descendants(pid):
    children = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        found.append(p)
        todo.extend(children.get(p, []))
    return found


def listening_sockets(pids):
    """(address, port) of every TCP socket in LISTEN state held open by one of `pids`."""
    inodes = set()
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").glob("*"):
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    found = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        for line in Path(table).read_text().splitlines()[1:]:
            cols = line.split()
            local, state, inode = cols[1], cols[3], cols[9]
            if state != "0A" or inode not in inodes:
                continue
            addr_hex, port_hex = local.split(":")
            if width == 8:
                addr = ".".join(str(b) for b in reversed(bytes.fromhex(addr_hex)))
            else:
                addr = "ipv6:" + addr_hex
            found.append((addr, int(port_hex, 16)))
    return found


def read_until(proc, pattern, timeout=120):
    """Read the process's stdout line by line until one matches `pattern`; return the match."""
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        seen.append(line)
        m = re.search(pattern, line)
        if m:
            return m
    pytest.fail(f"no line matching {pattern!r}; got {seen!r}; stderr: "
                f"{proc.stderr.read() if proc.poll() is not None else '(running)'}")


# ---------------------------------------------------------------------------------------------


def test_version(tmp_path):
    done = smcl("version", cwd=tmp_path)
    assert done.returncode == 0 and re.fullmatch(r"\d+\.\d+\.\d+\n", done.stdout)


def test_saved_session_holds_every_subsystem_and_verifies(short_session):
    rrd, summary = short_session
    assert summary["steps"] == STEPS and summary["sim_seconds"] == pytest.approx(STEPS / 20)
    assert summary["seed"] == 0 and summary["interrupted"] is False
    assert {"change_points", "working_memory", "short_term", "long_term", "concepts"} <= set(
        summary)
    rows = rows_by_path(rrd)
    for path in (R.IR_PATH, R.MOTOR_PATH, R.ROBOT_PATH, R.RAYS_PATH, R.DISTANCE_PATH):
        assert rows[path] == STEPS, path
    # every behavior's activation, every step
    activations = [p for p in rows if p.startswith(R.ACTIVATION_PATH + "/")]
    assert len(activations) >= 2 and all(rows[p] == STEPS for p in activations)
    assert rows[R.WINNER_PATH] >= 1 and rows[R.NEAREST_PATH] >= 1
    if summary["learning"]:
        # the detector scores every sample but the last `lag` ones
        assert 0 < rows[R.SCORES_PATH] < STEPS
        assert rows[R.AGGREGATE_PATH] == rows[R.THRESHOLD_PATH] == rows[R.SCORES_PATH]
        assert rows[R.CHANGE_POINTS_PATH] == summary["change_points"] > 0
        assert rows[R.EVENTS] == sum(summary["events"].values())
        assert rows[R.SIZES_PATH] >= 2
    assert len(RrdReader(rrd).blueprints()) == 1
    code, out = verify(rrd)
    assert code == 0, out


def test_headless_prints_the_summary_and_writes_no_recording(tmp_path):
    done = smcl("run", "--headless", "--minutes", "0.05", "--json", "s.json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["steps"] == 60 and summary["sim_seconds"] == pytest.approx(3.0)
    printed = json.loads(done.stdout.strip().splitlines()[-1])
    assert printed["steps"] == 60
    assert not list(tmp_path.rglob("*.rrd"))


def test_logging_does_not_change_the_session(short_session, tmp_path):
    _, saved = short_session
    done = smcl("run", "--headless", "--minutes", str(SHORT_MINUTES), "--json", "h.json",
                cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    headless = json.loads((tmp_path / "h.json").read_text())
    for key in ("steps", "change_points", "events", "working_memory", "short_term",
                "long_term", "concepts", "winners"):
        assert headless[key] == saved[key], key


def test_no_sink_and_no_display_saves_under_recordings(tmp_path):
    done = smcl("run", "--minutes", "0.05", "--no-learn", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (saved,) = (tmp_path / "recordings").glob("session-seed0-*.rrd")
    assert f"smcl view {saved.relative_to(tmp_path)}" in done.stdout
    assert rows_by_path(saved)[R.IR_PATH] == 60
    assert not any(p.startswith(R.CPD) for p in rows_by_path(saved))


def test_run_starts_from_saved_concepts(tmp_path):
    import numpy as np

    from smcl import LearnerConfig
    from smcl.concept import Concept
    from smcl.persistence import save_concepts

    rng = np.random.default_rng(1)
    saved = [Concept(id=100 + i, center=rng.random((130, 3)), dims=(0, 4, 9), mu=0.05,
                     sigma=0.01, n=5) for i in range(2)]
    save_concepts(tmp_path / "lm.npz", saved, config=LearnerConfig())
    done = smcl("run", "--minutes", "0.05", "--concepts", "lm.npz", "--save", "c.rrd",
                "--json", "c.json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "c.json").read_text())
    assert summary["long_term"] == 2
    assert sorted(c["id"] for c in summary["concepts"] if c["memory"] == "long_term") == [100, 101]
    rows = rows_by_path(tmp_path / "c.rrd")
    for cid in (100, 101):  # shown from the first step
        assert rows[f"{R.MEMORY_PATHS['long_term']}/c{cid}/signal"] == 1


def test_run_consolidate_ends_with_short_term_memory_moved_to_long_term(tmp_path):
    from app.cli import main

    code = main(["run", "--headless", "--minutes", "4", "--seed", "1", "--consolidate", "2",
                 "--json", str(tmp_path / "c.json"), "--concepts-out", str(tmp_path / "c.npz")])
    summary = json.loads((tmp_path / "c.json").read_text())
    assert code == 0
    moved = summary["events"].get("Consolidation", 0)
    assert moved >= 1, "nothing was left in short-term memory to move: the test is empty"
    assert summary["short_term"] == 0
    assert summary["long_term"] == moved + summary["events"].get("Promotion", 0)
    from smcl.persistence import load_concepts

    concepts, _ = load_concepts(tmp_path / "c.npz", n_sensors=8, n_motors=2)
    assert len(concepts) == summary["long_term"]


def test_stdout_carries_only_the_recording(tmp_path):
    out = tmp_path / "piped.rrd"
    with out.open("wb") as f:
        done = subprocess.run([*SMCL, "run", "--stdout", "--minutes", "0.05", "--no-learn"],
                              cwd=tmp_path, env=smcl_env(), stdout=f, stderr=subprocess.PIPE,
                              text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "smcl run:" in done.stderr  # our messages went to stderr
    code, log = verify(out)
    assert code == 0, log
    assert rows_by_path(out)[R.IR_PATH] == 60


def test_flags_that_cannot_work_say_why(tmp_path, monkeypatch, capsys):
    from app.cli import main

    monkeypatch.chdir(tmp_path)
    cases = [
        (["run", "--save", "a.rrd", "--stdout", "--minutes", "0.05"], "at most one of"),
        (["run", "--headless", "--concepts", "missing.npz"], "missing.npz"),
        (["run", "--headless", "--no-learn", "--concepts", "x.npz"], "--no-learn"),
        (["run", "--headless", "--minutes", "0"], "--minutes must be positive"),
        (["run", "--headless", "--speed", "0"], "--speed must be positive"),
        (["run", "--headless", "--consolidate", "-1"], "--consolidate must be an integer >= 0"),
        (["run", "--headless", "--no-learn", "--consolidate", "2"], "--no-learn"),
        (["run", "--headless", "--no-learn", "--split"], "--split needs the learner"),
        (["view", "nothing.rrd"], "nothing.rrd"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err, argv
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_run_leaves_a_verifiable_recording(tmp_path, signum):
    rrd, summary = tmp_path / "cut.rrd", tmp_path / "cut.json"
    proc = subprocess.Popen([*SMCL, "run", "--minutes", "600", "--save", str(rrd), "--json",
                             str(summary)], cwd=tmp_path, env=smcl_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        read_until(proc, r"^\s+1\.0 min: 1200 steps")  # the first progress line
        proc.send_signal(signum)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    result = json.loads(summary.read_text())
    assert result["interrupted"] is True and 1200 <= result["steps"] < 600 * 60 * 20
    code, out = verify(rrd)
    assert code == 0, out
    assert rows_by_path(rrd)[R.IR_PATH] == result["steps"]


def _stop(proc):
    """SIGINT `proc` and wait; if it hangs, kill it and what it started (no server outlives a
    failed test to load the machine for the tests after it)."""
    tree = descendants(proc.pid)
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            for pid in tree:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            proc.wait()


def test_serve_listens_on_loopback_only(tmp_path):
    proc = subprocess.Popen([*SMCL, "run", "--serve", "--minutes", "0.05", "--no-learn"],
                            cwd=tmp_path, env=smcl_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        url = read_until(proc, r"^serving (http://\S+)").group(1)
        assert url.startswith("http://127.0.0.1:")
        tree = descendants(proc.pid)
        sockets = listening_sockets(tree)
        ports = {int(p) for p in re.findall(r"127\.0\.0\.1(?::|%3A)(\d+)", url)}
        assert len(ports) == 2 and ports <= {port for _, port in sockets}
        assert sockets and all(addr == "127.0.0.1" for addr, _ in sockets), sockets
    finally:
        _stop(proc)
    assert proc.returncode == 0
    assert not [p for p in tree if Path(f"/proc/{p}").exists() and p != proc.pid], \
        "the rerun server outlived smcl"


def test_view_serves_a_recording_on_loopback_only(short_session, tmp_path):
    rrd, _ = short_session
    proc = subprocess.Popen([*SMCL, "view", str(rrd)], cwd=tmp_path, env=smcl_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = read_until(proc, r"at (http://\S+)").group(1)
        assert url.startswith("http://127.0.0.1:")
        sockets = listening_sockets(descendants(proc.pid))
        assert len(sockets) >= 2 and all(addr == "127.0.0.1" for addr, _ in sockets), sockets
    finally:
        _stop(proc)
    assert proc.returncode == 0
