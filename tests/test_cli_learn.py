"""``smcl learn`` over recorded streams, ``smcl run --record-stream / --concepts-out``, signals."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import SMCL, flashing_stream, smcl_env

from app.cli import main
from app.streams import read_stream, read_truth, truth_path, write_stream
from app.viewer import rerun_env, rerun_executable
from smcl.datasets.motifs import planted_motifs
from smcl.persistence import load_concepts

L_MIN = 40


@pytest.fixture(scope="module")
def planted():
    return planted_motifs(l_min=L_MIN, n_occurrences=10, seed=0)


@pytest.fixture(scope="module")
def learned(planted, tmp_path_factory):
    """``smcl learn`` in-process on the planted stream as CSV: (folder, summary, exit code)."""
    out = tmp_path_factory.mktemp("learn")
    write_stream(out / "planted.csv", planted.X, n_sensors=8, hz=20.0)
    code = main(["learn", str(out / "planted.csv"), "--l-min", str(L_MIN), "--quiet",
                 "--concepts-out", str(out / "concepts.npz"), "--json", str(out / "sum.json")])
    return out, json.loads((out / "sum.json").read_text()), code


def _majority(planted, concept):
    votes = {}
    for a, b in concept.occurrences:
        for o in planted.occurrences:
            overlap = min(b, o.stop) - max(a, o.start)
            if overlap > 0:
                votes[o.type] = votes.get(o.type, 0) + overlap
    return max(votes, key=votes.get) if votes else None


def test_learn_finds_the_planted_motifs_and_writes_a_loadable_concept_file(planted, learned):
    out, summary, code = learned
    assert code == 0
    assert summary["samples_seen"] == summary["samples"] == len(planted.X)
    assert (summary["n_sensors"], summary["n_motors"], summary["l_min"]) == (8, 2, L_MIN)
    concepts, header = load_concepts(out / "concepts.npz", n_sensors=8, n_motors=2)
    assert len(concepts) == summary["long_term"] >= 2
    assert header["extra"]["samples"] == len(planted.X)
    assert header["config"]["l_min"] == L_MIN
    labels = [_majority(planted, c) for c in concepts]
    # every long-term concept is one of the planted sensorimotor motifs, each a different one
    assert all(label is not None and label.startswith("sm") for label in labels), labels
    assert len(set(labels)) == len(labels)
    assert [c["id"] for c in summary["concepts"] if c["memory"] == "long_term"] == \
        [c.id for c in concepts]


def test_learn_from_saved_concepts_recognises_them(planted, learned, tmp_path):
    out, summary, _ = learned
    code = main(["learn", str(out / "planted.csv"), "--l-min", str(L_MIN), "--quiet",
                 "--concepts", str(out / "concepts.npz"), "--json", str(tmp_path / "again.json")])
    again = json.loads((tmp_path / "again.json").read_text())
    assert code == 0
    # the saved concepts start in LM and are matched there from the first occurrence on
    assert again["stats"]["matches_long"] > summary["stats"]["matches_long"]
    assert again["long_term"] >= summary["long_term"]
    first = {c["id"] for c in summary["concepts"] if c["memory"] == "long_term"}
    assert first <= {c["id"] for c in again["concepts"] if c["memory"] == "long_term"}


def test_learn_split_reaches_the_learner(tmp_path):
    # the stream of tests/test_split.py's learner test, whose concept splits on sensor 0
    write_stream(tmp_path / "s.csv", flashing_stream(), n_sensors=8, hz=20.0)
    got = {}
    for flag in ("--split", "--no-split"):
        assert main(["learn", str(tmp_path / "s.csv"), "--l-min", "40", "--quiet", flag,
                     "--json", str(tmp_path / f"{flag}.json")]) == 0
        got[flag] = json.loads((tmp_path / f"{flag}.json").read_text())
    assert got["--split"]["stats"]["splits"] > 0
    assert got["--split"]["events"].get("Split", 0) == got["--split"]["stats"]["splits"]
    assert got["--no-split"]["stats"]["splits"] == 0 and "Split" not in got["--no-split"]["events"]


def test_learn_consolidate_moves_what_short_term_memory_holds_at_the_end(planted, learned,
                                                                        tmp_path):
    out, summary, _ = learned
    short = [c["id"] for c in summary["concepts"] if c["memory"] == "short_term"]
    assert short, "nothing left in short-term memory: the comparison is empty"
    code = main(["learn", str(out / "planted.csv"), "--l-min", str(L_MIN), "--quiet",
                 "--consolidate", "2", "--concepts-out", str(tmp_path / "c.npz"),
                 "--json", str(tmp_path / "c.json")])
    got = json.loads((tmp_path / "c.json").read_text())
    assert code == 0
    assert got["short_term"] == 0
    assert got["long_term"] == summary["long_term"] + len(short)
    assert got["events"]["Consolidation"] == len(short) == got["stats"]["consolidated"]
    concepts, _ = load_concepts(tmp_path / "c.npz", n_sensors=8, n_motors=2)
    assert [c.id for c in concepts] == [
        c["id"] for c in summary["concepts"] if c["memory"] == "long_term"] + short


def test_learn_reads_a_robot_log_with_its_own_column_names(tmp_path):
    p = planted_motifs(n_sensors=4, n_motors=2, l_min=L_MIN, n_occurrences=8, seed=1)
    names = ["stamp", "front", "left", "right", "back", "v_left", "v_right"]
    rows = [",".join(names)] + [",".join([str(i), *(repr(float(v)) for v in r)])
                                for i, r in enumerate(p.X)]
    (tmp_path / "log.csv").write_text("\n".join(rows) + "\n")
    code = main(["learn", str(tmp_path / "log.csv"), "--sensors", "front,left,right,back",
                 "--motors", "5-6", "--l-min", str(L_MIN), "--quiet", "--save",
                 str(tmp_path / "log.rrd"), "--concepts-out", str(tmp_path / "c.npz"),
                 "--json", str(tmp_path / "s.json")])
    summary = json.loads((tmp_path / "s.json").read_text())
    assert code == 0
    assert summary["columns"] == names[1:]
    concepts, _ = load_concepts(tmp_path / "c.npz", n_sensors=4, n_motors=2)
    assert concepts and all(max(c.dims) < 6 for c in concepts)
    rc, report = _verify(tmp_path / "log.rrd")  # a recording of another layout than the sim's
    assert rc == 0, report


@pytest.mark.parametrize("argv, message", [
    (["learn", "{d}/none.csv"], "no such stream file"),
    (["learn", "{d}/bad.csv"], r"line 3: 1 values for 2 columns"),
    (["learn", "{d}/good.csv", "--l-min", "1"], "l_min must be at least 2"),
    (["learn", "{d}/good.csv", "--hz", "nan"], "--hz must be a positive number"),
    (["learn", "{d}/good.csv", "--save", "{d}/x.txt"], "--save .*: expected a .rrd file"),
    (["learn", "{d}/good.csv", "--concepts-out", "{d}"], "is a directory"),
    (["learn", "{d}/good.csv", "--concepts", "{d}/nothing.npz"], "no such file"),
    (["learn", "{d}/good.csv", "--sensors", "s0"], "give both --sensors and --motors"),
    (["learn", "{d}/sensors.csv"], "at least one sensor and one motor column"),
    (["run", "--minutes", "nan", "--headless"], "--minutes must be positive and finite, got nan"),
    (["run", "--minutes", "inf", "--headless"], "--minutes must be positive and finite, got inf"),
    (["run", "--seed", "-1", "--headless"], "--seed must be a non-negative integer"),
    (["run", "--headless", "--record-stream", "{d}/s.h5"], "expected a .npz or .csv file"),
    (["run", "--headless", "--no-learn", "--concepts-out", "{d}/c.npz"], "needs the learner"),
    # outputs are refused before any work is done, each naming its flag
    (["learn", "{d}/good.csv", "--l-min", "1000"],
     r"--l-min 1000: .* 20000 samples .* longer than the stream's 10"),
    (["learn", "{d}/good.csv", "--json", "{d}"], "--json .*: is a directory"),
    (["learn", "{d}/good.csv", "--json", "{d}/good.csv/x.json"], "good.csv is not a directory"),
    (["run", "--headless", "--json", "{d}"], "--json .*: is a directory"),
    (["run", "--minutes", "0.05", "--save", "{d}/x.txt"], "--save .*: expected a .rrd file"),
    (["experiment", "--sessions", "2", "--json", "{d}"], "--json .*: is a directory"),
    (["experiment", "--sessions", "2", "--save-concepts", "{d}/good.csv"],
     "--save-concepts .*: is a file, not a directory"),
    (["experiment", "--sessions", "2", "--save", "{d}/good.csv"], "is a file, not a directory"),
    (["experiment", "--sessions", "2", "--quantile", "2"], r"--quantile must be a number in"),
    (["experiment", "--sessions", "2", "--working-memory", "0"], "--working-memory must be"),
    (["experiment", "--sessions", "2", "--consolidate", "-1"], "consolidate must be an integer"),
    (["learn", "{d}/good.csv", "--consolidate", "-1"], "--consolidate must be an integer >= 0"),
    (["view", "{d}"], "is a directory; give a .rrd recording"),
    (["view", "{d}/good.csv"], "expected a .rrd recording"),
    (["run", "--concepts", "{d}/good.csv", "--headless"], r"not an \.npz archive"),
])
def test_bad_requests_exit_2_and_say_why(tmp_path, capsys, argv, message):
    (tmp_path / "bad.csv").write_text("s0,m0\n1,2\n3\n")
    (tmp_path / "good.csv").write_text("s0,m0\n" + "0,1\n" * 10)
    (tmp_path / "sensors.csv").write_text("s0,s1\n" + "0,1\n" * 10)
    code = main([a.format(d=tmp_path) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    assert f"smcl {argv[0]}: error:" in err
    assert __import__("re").search(message, err), err


def test_an_unwritable_place_and_an_absent_viewer_are_refused_before_the_run(tmp_path,
                                                                             capsys):
    import socket

    with socket.socket() as probe:  # a port nothing listens on once this closes
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    cases = [(["run", "--minutes", "0.05", "--connect", "--url",
               f"rerun+http://127.0.0.1:{port}/proxy"], "--connect: no viewer is listening")]
    if Path("/proc/self").is_dir():  # a file system nobody can create files in, root included
        cases += [(["run", "--headless", "--json", "/proc/x.json"],
                   "--json /proc/x.json: cannot write in /proc"),
                  (["experiment", "--sessions", "2", "--json", "/proc/x.json"],
                   "cannot write in /proc"),
                  (["learn", str(tmp_path / "good.csv"), "--concepts-out", "/proc/c.npz"],
                   "--concepts-out /proc/c.npz: cannot write in /proc")]
    (tmp_path / "good.csv").write_text("s0,m0\n" + "0,1\n" * 10)
    for argv, message in cases:
        assert main(argv) == 2, argv
        out = capsys.readouterr()
        assert message in out.err, (argv, out.err)
        assert "simulated minutes" not in out.out  # the session never started


def test_argparse_errors_exit_2_with_usage(capsys):
    for argv in (["learn"], ["learn", "x.csv", "--l-min", "ten"], ["experiment", "--sessions",
                                                                   "many"]):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        assert "usage: smcl" in capsys.readouterr().err


def test_a_dash_dash_value_is_refused_like_any_unparsable_one(capsys):
    """argparse stores ``[]`` for ``--minutes=--`` without calling ``float``: refused instead."""
    for argv, flag in ((["run", "--headless", "--minutes=--"], "--minutes"),
                       (["experiment", "--sessions=--"], "--sessions"),
                       (["learn", "x.csv", "--hz=--"], "--hz")):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        assert f"argument {flag}: invalid" in capsys.readouterr().err


def _verify(path):
    done = subprocess.run([rerun_executable(), "rrd", "verify", str(path)], env=rerun_env(),
                          capture_output=True, text=True, timeout=120)
    return done.returncode, done.stdout + done.stderr


def test_learn_save_writes_a_verifiable_recording(planted, tmp_path):
    write_stream(tmp_path / "short.npz", planted.X[:3000], n_sensors=8, hz=20.0)
    code = main(["learn", str(tmp_path / "short.npz"), "--l-min", str(L_MIN), "--quiet",
                 "--save", str(tmp_path / "learn.rrd")])
    assert code == 0
    rc, out = _verify(tmp_path / "learn.rrd")
    assert rc == 0, out
    from rerun.chunk import RrdReader

    paths = {chunk.entity_path for chunk in RrdReader(tmp_path / "learn.rrd").stream()}
    assert {"/signals/ir", "/signals/motor", "/cpd/scores", "/memory/sizes", "/events"} <= paths


def _wait_for(proc, text, timeout=120.0):
    """Read the child's stdout until a line contains `text`; return the lines read."""
    lines, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return lines
    raise AssertionError(f"never saw {text!r}: {lines}")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_learn_saves_the_concepts_and_exits_non_zero(planted, tmp_path, signum):
    # the planted stream four times over: its concepts are learned in the first pass, the signal
    # comes at the first progress line (10 simulated minutes = 12,000 samples)
    write_stream(tmp_path / "long.npz", np.tile(planted.X, (4, 1)), n_sensors=8, hz=20.0)
    proc = subprocess.Popen(
        [*SMCL, "learn", "long.npz", "--l-min", str(L_MIN), "--concepts-out", "c.npz",
         "--save", "l.rrd", "--json", "s.json"],
        cwd=tmp_path, env=smcl_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(proc, "10.0 min")
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["interrupted"] is True
    assert 12_000 <= summary["samples_seen"] < summary["samples"]
    concepts, header = load_concepts(tmp_path / "c.npz")
    assert len(concepts) == summary["long_term"] >= 2
    assert header["extra"]["samples"] == summary["samples_seen"]
    assert f"interrupted at sample {summary['samples_seen']}" in err
    assert f"kept: recording l.rrd closed; saved {len(concepts)} long-term concepts to c.npz" \
        in err
    rc, report = _verify(tmp_path / "l.rrd")
    assert rc == 0, report


def test_a_signal_mid_run_keeps_the_stream_and_the_concepts(tmp_path):
    proc = subprocess.Popen(
        [*SMCL, "run", "--headless", "--minutes", "600", "--record-stream", "s.csv",
         "--concepts-out", "c.npz", "--json", "r.json"],
        cwd=tmp_path, env=smcl_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(proc, "1.0 min")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    summary = json.loads((tmp_path / "r.json").read_text())
    assert summary["interrupted"] is True
    stream = read_stream(tmp_path / "s.csv")
    truth = read_truth(truth_path(tmp_path / "s.csv"))
    assert len(stream) == len(truth["step"]) == summary["steps"] >= 1200
    np.testing.assert_array_equal(truth["step"], np.arange(summary["steps"]))
    concepts, header = load_concepts(tmp_path / "c.npz")
    assert len(concepts) == summary["long_term"]
    assert header["extra"] == {"seed": 0, "steps": summary["steps"]}
    assert "interrupted; kept: stream of" in err and "long-term concepts to c.npz" in err


def test_a_recorded_session_learns_the_same_offline(tmp_path):
    """``run --record-stream`` then ``learn`` on the file: the learner sees the same stream."""
    assert main(["run", "--headless", "--minutes", "1", "--record-stream",
                 str(tmp_path / "s.npz"), "--json", str(tmp_path / "run.json")]) == 0
    assert main(["learn", str(tmp_path / "s.npz"), "--quiet",
                 "--json", str(tmp_path / "learn.json")]) == 0
    run = json.loads((tmp_path / "run.json").read_text())
    offline = json.loads((tmp_path / "learn.json").read_text())
    assert offline["samples"] == run["steps"] == 1200
    assert offline["events"] == run["events"]
    assert offline["concepts"] == run["concepts"]


def _interrupt_experiment(tmp_path, args: list[str]) -> tuple[int, str]:
    """Run ``smcl experiment ARGS`` (with ``--save-concepts lm``) in `tmp_path`, SIGTERM it as
    soon as learning session 1's concepts are saved; return its exit code and stderr."""
    proc = subprocess.Popen([*SMCL, "experiment", *args], cwd=tmp_path, env=smcl_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 180
        while not (tmp_path / "lm" / "session-01.npz").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=180)
    finally:
        proc.kill()
    return proc.returncode, err


def test_a_signal_to_a_parallel_experiment_cancels_the_sessions_not_started(tmp_path):
    # learning session 1 done, its nine evaluation sessions queued for two workers: the signal
    # lands while the first of them run; the rest must not start (they once all ran first)
    code, err = _interrupt_experiment(
        tmp_path, ["--sessions", "20", "--learn-every", "10", "--minutes", "2", "--workers", "2",
                   "--quiet", "--save-concepts", "lm", "--save", "rec"])
    assert code == 130, err
    assert "smcl experiment: interrupted" in err
    assert [p.name for p in (tmp_path / "lm").glob("session-*.npz")] == ["session-01.npz"]
    started = sorted(p.name for p in (tmp_path / "rec").glob("session-*.rrd"))
    assert "session-01.rrd" in started and "session-11.rrd" not in started
    evaluations = [n for n in started if n != "session-01.rrd"]
    assert len(evaluations) < 9, started


def test_a_signal_mid_experiment_keeps_the_finished_sessions_concepts(tmp_path):
    code, err = _interrupt_experiment(
        tmp_path, ["--sessions", "20", "--learn-every", "1", "--minutes", "2", "--workers", "1",
                   "--quiet", "--save-concepts", "lm"])
    assert code == 130, err
    assert "smcl experiment: interrupted; the concepts of the learning sessions finished so " \
           "far are in lm" in err
    saved = sorted(p.name for p in (tmp_path / "lm").glob("session-*.npz"))
    assert saved and len(saved) < 20
    for name in saved:
        _, header = load_concepts(tmp_path / "lm" / name)
        assert header["extra"]["session"] == int(name[8:10])
