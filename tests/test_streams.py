"""Recorded sensorimotor streams: round trips through npz and CSV, and every bad file refused."""

from __future__ import annotations

import numpy as np
import pytest

from app.streams import (
    StreamFileError,
    StreamRecorder,
    read_stream,
    read_truth,
    truth_path,
    write_stream,
    write_truth,
)
from smcl.datasets.motifs import planted_motifs


@pytest.fixture(scope="module")
def planted():
    return planted_motifs(l_min=40, n_occurrences=2, seed=3)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_round_trip_is_bit_for_bit(tmp_path, planted, suffix):
    X = planted.X.copy()
    X[5, 3] = 1e-300  # tiny and huge finite values survive CSV's 17 digits
    X[6, 9] = -123456.789012345678
    path = write_stream(tmp_path / f"s{suffix}", X, n_sensors=8, hz=20.0)
    stream = read_stream(path)
    assert stream.X.dtype == np.float64
    np.testing.assert_array_equal(stream.X, X)
    assert (stream.n_sensors, stream.n_motors, stream.hz) == (8, 2, 20.0)
    assert stream.columns == tuple([f"s{i}" for i in range(8)] + ["m0", "m1"])


def test_csv_with_its_own_column_names_and_flags(tmp_path):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(50, 4))
    path = tmp_path / "robot.csv"
    lines = ["time,left_ir,right_ir,wheel_l,wheel_r"]
    lines += [",".join([f"{i * 0.1:.1f}", *(repr(float(v)) for v in row)])
              for i, row in enumerate(X)]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(StreamFileError, match=r"unknown column\(s\) \['left_ir', 'right_ir'"):
        read_stream(path)
    stream = read_stream(path, sensors="left_ir,right_ir", motors="3-4")
    np.testing.assert_array_equal(stream.X, X)
    assert stream.columns == ("left_ir", "right_ir", "wheel_l", "wheel_r")
    assert stream.skipped == ("time",)
    # motors before sensors in the file: the stream is still sensors first
    swapped = read_stream(path, sensors=["wheel_l"], motors=[1])
    np.testing.assert_array_equal(swapped.X, X[:, [2, 0]])


def test_names_say_which_columns_are_sensors(tmp_path):
    path = tmp_path / "named.csv"
    path.write_text("step,ir0,ir1,motor_left,motor_right\n0,0.1,0.2,1,1\n1,0.3,0.4,1,-1\n")
    stream = read_stream(path)
    assert (stream.n_sensors, stream.n_motors, stream.skipped) == (2, 2, ("step",))
    np.testing.assert_array_equal(stream.X, [[0.1, 0.2, 1, 1], [0.3, 0.4, 1, -1]])


def test_npz_layouts(tmp_path):
    rng = np.random.default_rng(1)
    s, m = rng.normal(size=(30, 3)), rng.normal(size=(30, 2))
    np.savez(tmp_path / "parts.npz", sensors=s, motors=m)
    stream = read_stream(tmp_path / "parts.npz")
    np.testing.assert_array_equal(stream.X, np.hstack([s, m]))
    assert (stream.n_sensors, stream.n_motors) == (3, 2)
    np.savez(tmp_path / "plain.npz", data=np.hstack([s, m]).astype(np.float32))
    with pytest.raises(StreamFileError, match="unknown column"):
        read_stream(tmp_path / "plain.npz")
    stream = read_stream(tmp_path / "plain.npz", sensors="0-2", motors="3,4")
    np.testing.assert_allclose(stream.X, np.hstack([s, m]), rtol=1e-6)
    np.savez(tmp_path / "cols.npz", data=np.hstack([s, m]),
             columns=np.array(["s0", "s1", "s2", "m0", "m1"]))
    assert read_stream(tmp_path / "cols.npz").n_sensors == 3


def _csv(tmp_path, text, name="bad.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ("", "the file is empty"),
    ("# only a comment\n", "no header and no samples"),
    ("s0,m0\n", r"no samples \(only a header\)"),
    ("0.1,0.2\n0.3,0.4\n", "line 1: no header"),
    ("s0,m0\n1,2\n3\n", r"line 3: 1 values for 2 columns \(ragged"),
    ("s0,m0\n1,2\n3,abc\n", r"line 3, column 'm0': 'abc' is not a number"),
    ("s0,m0\n1,2\nnan,3\n", r"non-finite value \(nan\) at line 3 \(sample 1\), column 's0'"),
    ("s0,m0\n1,inf\n", r"non-finite value \(inf\) at line 2 \(sample 0\), column 'm0'"),
    ("# c\ns0,m0\n\n1,2\n# c\nnan,3\n", r"at line 6 \(sample 1\), column 's0'"),
    ("s0,s0\n1,2\n", "distinct"),
    ("s0,m0,speed\n1,2,3\n", r"unknown column\(s\) \['speed'\]"),
    ("s0,m0\n1+2j,3\n", "'1\\+2j' is not a number"),
])
def test_bad_csv_says_what_is_wrong(tmp_path, text, message):
    with pytest.raises(StreamFileError, match=message) as info:
        read_stream(_csv(tmp_path, text))
    assert "bad.csv" in str(info.value)


def test_bad_npz_says_what_is_wrong(tmp_path):
    cases = {
        "strings": (dict(data=np.array([["a", "b"], ["c", "d"]])), "holds text"),
        "complex": (dict(data=np.ones((3, 2), dtype=complex)), "holds complex"),
        "bools": (dict(data=np.ones((3, 2), dtype=bool)), "holds booleans"),
        "objects": (dict(data=np.array([[1, None]], dtype=object)), "Python objects"),
        "oned": (dict(data=np.ones(5)), r"shape \(5,\); a stream is 2-D"),
        "threed": (dict(data=np.ones((2, 2, 2))), "a stream is 2-D"),
        "nan": (dict(sensors=np.array([[0.0], [np.nan]]), motors=np.ones((2, 1))),
                r"non-finite value \(nan\) at sample 1, column 's0'"),
        "unequal": (dict(sensors=np.ones((3, 2)), motors=np.ones((4, 1))), "one row per sample"),
        "several": (dict(a=np.ones((2, 2)), b=np.ones((2, 2))), r"found arrays \['a', 'b'\]"),
        "norows": (dict(data=np.ones((0, 3)), columns=np.array(["s0", "s1", "m0"])),
                   "no samples"),
        "fewnames": (dict(data=np.ones((2, 3)), columns=np.array(["s0", "m0"])),
                     "2 column names for 3 columns"),
    }
    for name, (arrays, message) in cases.items():
        path = tmp_path / f"{name}.npz"
        np.savez(path, **arrays, allow_pickle=True) if name == "objects" else \
            np.savez(path, **arrays)
        with pytest.raises(StreamFileError, match=message):
            read_stream(path)
    (tmp_path / "junk.npz").write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(StreamFileError, match="corrupt or truncated|not a readable"):
        read_stream(tmp_path / "junk.npz")
    good = write_stream(tmp_path / "good.npz", np.ones((100, 3)), n_sensors=2)
    (tmp_path / "cut.npz").write_bytes(good.read_bytes()[:200])
    with pytest.raises(StreamFileError, match="cut.npz"):
        read_stream(tmp_path / "cut.npz")


def test_missing_file_unknown_extension_and_bad_flags(tmp_path):
    with pytest.raises(StreamFileError, match="no such stream file"):
        read_stream(tmp_path / "nowhere.csv")
    with pytest.raises(StreamFileError, match="unknown stream format '.txt'"):
        read_stream(tmp_path / "x.txt")
    path = _csv(tmp_path, "a,b,c\n1,2,3\n", "ok.csv")
    with pytest.raises(StreamFileError, match="give both --sensors and --motors"):
        read_stream(path, sensors="a")
    with pytest.raises(StreamFileError, match="--motors: no column 'z'"):
        read_stream(path, sensors="a", motors="z")
    with pytest.raises(StreamFileError, match="index 7 out of range 0..2"):
        read_stream(path, sensors="a", motors="7")
    with pytest.raises(StreamFileError, match=r"\['b'\] are given as both"):
        read_stream(path, sensors="a,b", motors="b,c")
    with pytest.raises(StreamFileError, match="range '2-1' runs backwards"):
        read_stream(path, sensors="2-1", motors="0")


def test_write_refuses_what_it_could_not_read_back(tmp_path):
    with pytest.raises(StreamFileError, match="non-finite value at row 1, column 0"):
        write_stream(tmp_path / "x.csv", [[0.0, 1.0], [np.nan, 1.0]], n_sensors=1)
    with pytest.raises(StreamFileError, match="2-D numeric"):
        write_stream(tmp_path / "x.csv", ["a", "b"], n_sensors=1)
    with pytest.raises(StreamFileError, match="unknown stream format"):
        write_stream(tmp_path / "x.json", np.ones((2, 2)), n_sensors=1)
    assert not list(tmp_path.iterdir())  # nothing half-written


def test_an_atomic_write_keeps_the_old_file_on_failure(tmp_path, monkeypatch):
    path = write_stream(tmp_path / "s.npz", np.ones((10, 2)), n_sensors=1)
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr("app.streams.os.replace", boom)
    with pytest.raises(OSError, match="disk full"):
        write_stream(path, np.zeros((10, 2)), n_sensors=1)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["s.npz"]  # no temporary file left


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_truth_goes_to_its_own_file(tmp_path, suffix):
    stream = tmp_path / f"run{suffix}"
    assert truth_path(stream) == tmp_path / f"run.truth{suffix}"
    truth = {"step": np.arange(3), "nearest_type": np.array(["none", "cube", "wall"]),
             "nearest_distance": np.array([0.5, 0.01, -0.002])}
    write_truth(truth_path(stream), truth)
    back = read_truth(truth_path(stream))
    np.testing.assert_array_equal(back["nearest_type"], truth["nearest_type"])
    np.testing.assert_array_equal(back["nearest_distance"], truth["nearest_distance"])
    np.testing.assert_array_equal(back["step"], truth["step"])


def test_stream_recorder_keeps_what_the_learner_saw_and_the_truth_apart(tmp_path):
    from app.session import Session

    recorder = StreamRecorder(tmp_path / "session.npz")
    seen = []

    class Learner:
        def update(self, x):
            seen.append(np.array(x))
            return []

    with Session(seed=2, learner=Learner(), observers=[recorder]) as session:
        session.run(steps=150)
    stream_path, truth_file = recorder.write()
    stream = read_stream(stream_path)
    np.testing.assert_array_equal(stream.X, np.vstack(seen))
    assert (stream.n_sensors, stream.n_motors, stream.hz) == (8, 2, 20.0)
    truth = read_truth(truth_file)
    assert len(truth["nearest_type"]) == 150
    assert set(truth["nearest_type"]) <= {"none", "cylinder", "cube", "wall", "corner"}
    assert "nearest_type" not in np.load(stream_path).files


def test_stream_recorder_refuses_a_bad_extension_up_front(tmp_path):
    with pytest.raises(StreamFileError, match="use .npz or .csv"):
        StreamRecorder(tmp_path / "s.parquet")
