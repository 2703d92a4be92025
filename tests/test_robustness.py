"""Bad input at every public entry point: a property-based sweep (hypothesis).

Each entry point is given NaN, inf, wrong shapes, wrong dtypes (strings, objects, complex), empty
input, constant input, huge values and nonsense configurations. What we demand:

- a rejected input raises the module's own error (`InputError`, `ConfigError`,
  `StreamFileError`, `MemoryFileError`, exit status 2 for the CLI) whose message names what is
  wrong;
- the object that rejected it is exactly as it was (a deep snapshot of its state compares equal),
  and it goes on with the next good sample as if the bad one had never come;
- accepted input leaves the learner working (finite scores in [0, 1]).

Bugs found in modules owned by others are tests marked ``xfail(strict=True)`` at the end.
"""

from __future__ import annotations

import collections
import copy
import dataclasses
import math
import re
import types
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from app.streams import StreamFileError, read_stream, write_stream
from smcl.change_point import RSST, ChangeDetector
from smcl.concept import Concept
from smcl.config import LearnerConfig
from smcl.datasets.motifs import planted_motifs
from smcl.errors import ConfigError, InputError
from smcl.learner import ConceptLearner
from smcl.persistence import MemoryFileError, load_concepts, save_concepts

FEW = settings(deadline=None, max_examples=40,
               suppress_health_check=[HealthCheck.function_scoped_fixture,
                                      HealthCheck.too_slow])
SOME = settings(FEW, max_examples=15)
N_DIMS = 10
CONFIG = LearnerConfig(l_min=20)


# ---------------------------------------------------------------------------------------------
# a deep, comparable snapshot of an object's state


def snapshot(obj, _seen=None):
    """Return a structure of plain values equal for two objects exactly when their states are.

    Arrays compare by dtype, shape and bytes (so NaN == NaN and -0.0 != 0.0), floats by repr,
    objects by the snapshot of their attributes; cycles are cut.
    """
    seen = set() if _seen is None else _seen
    if isinstance(obj, (type(None), bool, int, str, bytes)):
        return obj
    if isinstance(obj, float):
        return ("float", repr(obj))
    if isinstance(obj, np.generic):
        return ("np", obj.dtype.str, obj.tobytes())
    if isinstance(obj, np.ndarray):
        return ("nd", obj.dtype.str, obj.shape, np.ascontiguousarray(obj).tobytes())
    if isinstance(obj, (types.FunctionType, types.MethodType, types.BuiltinFunctionType, type)):
        return ("callable", getattr(obj, "__qualname__", repr(obj)))
    if isinstance(obj, np.random.Generator):
        return ("rng", repr(obj.bit_generator.state))
    if id(obj) in seen:
        return ("cycle", type(obj).__name__)
    seen = seen | {id(obj)}
    if isinstance(obj, dict):
        return ("dict", sorted((repr(k), snapshot(v, seen)) for k, v in obj.items()))
    if isinstance(obj, (list, tuple, collections.deque)):
        return (type(obj).__name__, [snapshot(v, seen) for v in obj])
    if isinstance(obj, (set, frozenset)):
        return ("set", sorted(repr(v) for v in obj))
    state = {}
    if hasattr(obj, "__dict__"):
        state.update(vars(obj))
    for cls in type(obj).__mro__:
        for name in getattr(cls, "__slots__", ()):
            if hasattr(obj, name):
                state[name] = getattr(obj, name)
    return (type(obj).__name__, snapshot(state, seen))


@pytest.fixture(scope="module")
def good_stream():
    return planted_motifs(l_min=20, n_occurrences=3, seed=0).X


@pytest.fixture(scope="module")
def warm(good_stream):
    """A learner that has seen 400 samples (its detector scoring, buffers full of data)."""
    learner = ConceptLearner(CONFIG)
    learner.process(good_stream[:400])
    return learner


def test_snapshot_sees_a_change_anywhere(warm):
    a, b = copy.deepcopy(warm), copy.deepcopy(warm)
    assert snapshot(a) == snapshot(b)
    b.detector.rsst._buf[3, 5] += 1e-12  # deep inside the detector's ring buffer
    assert snapshot(a) != snapshot(b)


# ---------------------------------------------------------------------------------------------
# bad samples: strategies with the message each must get


def _vector(n=N_DIMS):
    return st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n)


@st.composite
def bad_samples(draw):
    """(bad sample, regex its error message must match)."""
    kind = draw(st.sampled_from(["nonfinite", "huge", "length", "shape2d", "string", "object",
                                 "complex", "ragged", "none", "scalar", "empty"]))
    base = draw(_vector())
    if kind == "huge":  # finite, but its square overflows the RSST's Hankel products
        p = draw(st.integers(0, N_DIMS - 1))
        base[p] = draw(st.sampled_from([1, -1])) * draw(st.floats(1.0000001e100, 1e308))
        return np.array(base), re.escape(f"magnitude above 1e+100 at position ({p},)")
    if kind == "nonfinite":
        positions = draw(st.lists(st.integers(0, N_DIMS - 1), min_size=1, max_size=3,
                                  unique=True))
        values = [draw(st.sampled_from([math.nan, math.inf, -math.inf])) for _ in positions]
        for p, v in zip(positions, values, strict=True):
            base[p] = v
        as_array = draw(st.booleans())
        x = np.array(base) if as_array else base
        return x, re.escape(f"non-finite values (NaN or inf) at positions {sorted(positions)}")
    if kind == "length":
        n = draw(st.integers(0, 25).filter(lambda k: k != N_DIMS))
        return draw(_vector(n)), rf"must have {N_DIMS} values, got shape \({n},\)"
    if kind == "shape2d":
        rows = draw(st.sampled_from([1, 2, 5]))
        return np.zeros((rows, N_DIMS)), rf"must have {N_DIMS} values, got shape \({rows}, "
    if kind == "string":
        return [draw(st.text(max_size=4)) for _ in range(N_DIMS)], "must be numeric, got dtype <U"
    if kind == "object":
        return np.array(base, dtype=object), "must be numeric, got dtype object"
    if kind == "complex":
        return np.array(base) + 1j, "must be numeric, got dtype complex128"
    if kind == "ragged":
        return [base, base[:3]], "could not be read as a numeric array"
    if kind == "none":
        return None, "must be numeric, got dtype object"
    if kind == "scalar":
        return draw(st.floats(-1, 1)), rf"must have {N_DIMS} values, got shape \(\)"
    return [], rf"must have {N_DIMS} values, got shape \(0,\)"


# ---------------------------------------------------------------------------------------------
# the learner


@FEW
@given(bad=bad_samples(), after=st.integers(1, 40))
def test_learner_rejects_a_bad_sample_unchanged_and_goes_on(warm, good_stream, bad, after):
    x, message = bad
    learner, twin = copy.deepcopy(warm), copy.deepcopy(warm)
    before = snapshot(learner)
    with pytest.raises(InputError, match=message):
        learner.update(x)
    assert snapshot(learner) == before
    # the next good samples: exactly as for a learner that never saw the bad one
    nxt = good_stream[400 : 400 + after]
    assert [repr(e) for e in learner.process(nxt)] == [repr(e) for e in twin.process(nxt)]
    assert snapshot(learner) == snapshot(twin)


@st.composite
def bad_matrices(draw):
    kind = draw(st.sampled_from(["nonfinite", "width", "dtype", "ndim"]))
    rows = draw(st.integers(1, 30))
    X = np.zeros((rows, N_DIMS))
    if kind == "nonfinite":
        r, c = draw(st.integers(0, rows - 1)), draw(st.integers(0, N_DIMS - 1))
        X[r, c] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        return X, rf"non-finite values \(NaN or inf\); first at row {r}, column {c}"
    if kind == "width":
        w = draw(st.integers(1, 20).filter(lambda k: k != N_DIMS))
        return np.zeros((rows, w)), rf"must have shape \(T, {N_DIMS}\), got \({rows}, {w}\)"
    if kind == "dtype":
        dtype = draw(st.sampled_from([complex, object, str]))
        return X.astype(dtype), "must be numeric, got dtype"
    return np.zeros((rows, N_DIMS, 2)), rf"must have shape \(T, {N_DIMS}\)"


@FEW
@given(bad=bad_matrices())
def test_learner_process_rejects_a_bad_array_before_consuming_any_of_it(warm, bad):
    X, message = bad
    learner = copy.deepcopy(warm)
    before = snapshot(learner)
    with pytest.raises(InputError, match=message):
        learner.process(X)
    assert snapshot(learner) == before


def test_empty_input_is_nothing_and_empty_vector_is_an_error(warm):
    learner = copy.deepcopy(warm)
    before = snapshot(learner)
    assert learner.process(np.empty((0, N_DIMS))) == []
    assert snapshot(learner) == before
    with pytest.raises(InputError, match=r"must have shape \(T, 10\), got \(0,\)"):
        learner.process([])


@SOME
@given(value=st.one_of(st.floats(-1e6, 1e6), st.sampled_from([0.0, -0.0, 1e-300, 1e6])),
       n=st.integers(200, 700))
def test_constant_input_is_no_change(value, n):
    learner = ConceptLearner(CONFIG)
    events = learner.process(np.full((n, N_DIMS), value))
    assert events == [] and learner.stats["change_points"] == 0
    assert learner.t == n
    scores = learner.detector.last_scores
    assert scores is not None and np.all(scores == 0.0)


@SOME
@given(scale=st.sampled_from([1e-12, 1e-3, 1.0, 1e3, 1e12]), shift=st.floats(-1e6, 1e6))
def test_scaled_and_shifted_streams_keep_scores_in_0_1(good_stream, scale, shift):
    learner = ConceptLearner(CONFIG)
    learner.process(good_stream[:700] * scale + shift)
    scores = learner.detector.last_scores
    assert scores is not None and np.all(np.isfinite(scores))
    assert np.all((0.0 <= scores) & (scores <= 1.0))


# ---------------------------------------------------------------------------------------------
# the detector


@pytest.fixture(scope="module")
def warm_detectors(good_stream):
    rsst, detector = RSST(CONFIG), ChangeDetector(CONFIG)
    for x in good_stream[:400]:
        rsst.update(x)
        detector.update(x)
    return rsst, detector


@FEW
@given(bad=bad_samples(), which=st.sampled_from(["rsst", "detector"]))
def test_detectors_reject_a_bad_sample_unchanged_and_go_on(warm_detectors, good_stream, bad,
                                                           which):
    x, message = bad
    warm_one = warm_detectors[0 if which == "rsst" else 1]
    obj, twin = copy.deepcopy(warm_one), copy.deepcopy(warm_one)
    before = snapshot(obj)
    with pytest.raises(InputError, match=message):
        obj.update(x)
    assert snapshot(obj) == before
    for row in good_stream[400:420]:
        a, b = obj.update(row), twin.update(row)
        assert repr(a) == repr(b)
    assert snapshot(obj) == snapshot(twin)


def test_detector_of_the_wrong_width_says_so():
    with pytest.raises(InputError, match="n_dims must be at least 1, got 0"):
        RSST(CONFIG, n_dims=0)
    with pytest.raises(InputError, match=r"must have 3 values, got shape \(10,\)"):
        ChangeDetector(CONFIG, n_dims=3).update(np.zeros(10))


# ---------------------------------------------------------------------------------------------
# configurations

_LEARNER_INTS = ["n_sensors", "n_motors", "l_min", "working_memory_size", "short_term_size",
                 "n_min", "hankel_gap", "change_window", "peak_window", "shape_stride",
                 "stream_block"]
_LEARNER_FLOATS = ["zeta", "match_level", "robust_power", "change_threshold", "score_decay",
                   "silence_energy", "noise_floor", "level_scale", "spread_scale"]
_LEARNER_CHOICES = ["match_ties", "extension", "combine", "cmd_metric", "rsst_variant"]


@FEW
@given(data=st.data())
def test_learner_config_nonsense_names_the_parameter(data):
    kind = data.draw(st.sampled_from(["int", "float", "choice", "bool", "stretches"]))
    if kind == "int":
        name = data.draw(st.sampled_from(_LEARNER_INTS))
        value = data.draw(st.sampled_from([-1, -10**9, 2.5, "3", None, math.nan, 1j, [3],
                                           True]))
    elif kind == "float":
        name = data.draw(st.sampled_from(_LEARNER_FLOATS))
        value = data.draw(st.sampled_from([math.nan, math.inf, -math.inf, -1.0, "0.5", None,
                                           1j, 1e300, -1e300]))
        assume(not (value == 1e300 and name in ("robust_power", "silence_energy", "noise_floor",
                                                "level_scale", "spread_scale")))
    elif kind == "choice":
        name = data.draw(st.sampled_from(_LEARNER_CHOICES))
        value = data.draw(st.sampled_from(["", "BEST", "nonsense", 1, None]))
    elif kind == "bool":
        name = data.draw(st.sampled_from(["count_repeats", "cmd_all_windows"]))
        value = data.draw(st.sampled_from([0, 1, "yes", None]))
    else:
        name = "match_stretches"
        value = data.draw(st.sampled_from([(), (0.0, math.nan), (2.0,), [0.0], "0", None]))
    with pytest.raises(ConfigError) as info:
        LearnerConfig(**{name: value})
    assert name in str(info.value) or (name == "zeta" and "alpha" in str(info.value)), \
        (name, value, str(info.value))


def test_learner_config_relations_are_explained():
    with pytest.raises(ConfigError, match="l_min must exceed w_hat"):
        LearnerConfig(l_min=3, zeta=0.9)
    with pytest.raises(ConfigError, match=r"l_max \(50\) must be at least l_min \(120\)"):
        LearnerConfig(l_max=50)
    with pytest.raises(ConfigError, match="n_sensors \\+ n_motors must be at least 1"):
        LearnerConfig(n_sensors=0, n_motors=0)


_WORLD_POSITIVE = ["arena_size", "wall_height", "object_height", "body_radius", "wheel_radius",
                   "top_speed_rps", "wheel_force", "sensor_range", "control_hz"]
_WORLD_NONNEG = ["min_gap", "wall_gap", "start_clearance", "sensor_noise", "corner_range"]


@FEW
@given(data=st.data())
def test_world_config_nonsense_names_the_parameter(data):
    from app.world import WorldConfig

    kind = data.draw(st.sampled_from(["positive", "nonneg", "int", "pair", "prob"]))
    if kind == "positive":
        name = data.draw(st.sampled_from(_WORLD_POSITIVE))
        value = data.draw(st.sampled_from([0.0, -1.0, math.nan, math.inf, "1", None, True, 1j]))
    elif kind == "nonneg":
        name = data.draw(st.sampled_from(_WORLD_NONNEG))
        value = data.draw(st.sampled_from([-1e-9, -1e300, math.nan, -math.inf, "0", None]))
    elif kind == "int":
        name = data.draw(st.sampled_from(["n_objects", "physics_substeps", "solver_iterations",
                                          "max_attempts"]))
        value = data.draw(st.sampled_from([-1, 2.5, "3", None, math.nan]))
        assume(not (name == "n_objects" and value == -1))  # n_objects >= 0 checked separately
    elif kind == "pair":
        name = data.draw(st.sampled_from(["cylinder_radius", "cube_side", "n_cylinders"]))
        value = data.draw(st.sampled_from([(0.05,), (0.1, 0.05), (-1.0, 1.0), "ab", None,
                                           (math.nan, 0.1)]))
    else:
        name, value = "line_probability", data.draw(st.sampled_from([-0.1, 1.5, math.nan]))
    with pytest.raises(ConfigError) as info:
        WorldConfig(**{name: value})
    assert name in str(info.value), (name, value, str(info.value))


# ---------------------------------------------------------------------------------------------
# the world


@pytest.fixture(scope="module")
def worlds():
    from app.world import World

    a, b = World(), World()
    a.reset(seed=5)
    b.reset(seed=5)
    yield a, b
    a.close()
    b.close()


@st.composite
def bad_actions(draw):
    kind = draw(st.sampled_from(["range", "nonfinite", "length", "dtype"]))
    if kind == "range":
        big = draw(st.floats(1.0, 1e300, exclude_min=True))
        sign = draw(st.sampled_from([1, -1]))
        side = draw(st.integers(0, 1))
        action = [0.5, 0.5]
        action[side] = sign * big
        return np.array(action), r"action must be two finite wheel commands in \[-1, 1\]"
    if kind == "nonfinite":
        v = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        as_array = draw(st.booleans())
        action = [v, 0.0]
        return (np.array(action) if as_array else action), "action"
    if kind == "length":
        n = draw(st.sampled_from([0, 1, 3, 10]))
        return np.zeros(n), rf"action must have 2 values, got shape \({n},\)"
    dtype = draw(st.sampled_from([complex, object, str]))
    return np.zeros(2).astype(dtype), "action must be numeric"


@FEW
@given(bad=bad_actions())
def test_world_step_rejects_a_bad_action_unchanged(worlds, bad):
    action, message = bad
    world, _ = worlds
    before = (world.step_count, world.sim_time, world.pose.tobytes())
    with pytest.raises(InputError, match=message):
        world.step(action)
    assert (world.step_count, world.sim_time, world.pose.tobytes()) == before


def test_world_goes_on_as_if_no_bad_action_came(worlds):
    """Runs after the sweep above: the world that rejected every bad action is its twin."""
    a, b = worlds
    rng = np.random.default_rng(0)
    for _ in range(30):
        action = rng.uniform(-1, 1, 2)
        obs_a, info_a = a.step(action)
        obs_b, info_b = b.step(action)
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(info_a["pose"], info_b["pose"])


# ---------------------------------------------------------------------------------------------
# the stream readers


@SOME
@given(text=st.text(alphabet=st.sampled_from(list("s0m1,.-e\n#nainf xyz")), max_size=80))
def test_any_csv_text_is_a_stream_or_a_stream_error(tmp_path, text):
    path = tmp_path / "junk.csv"
    path.write_text(text)
    try:
        stream = read_stream(path)
    except StreamFileError as exc:
        assert str(path) in str(exc)
    else:
        assert len(stream) >= 1 and np.all(np.isfinite(stream.X))


@SOME
@given(rows=st.integers(1, 30), cols=st.integers(2, 6), data=st.data())
def test_a_nonfinite_cell_is_named_by_line_sample_and_column(tmp_path, rows, cols, data):
    X = np.zeros((rows, cols))
    r, c = data.draw(st.integers(0, rows - 1)), data.draw(st.integers(0, cols - 1))
    X[r, c] = data.draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    suffix = data.draw(st.sampled_from([".csv", ".npz"]))
    path = tmp_path / f"t{suffix}"
    if suffix == ".csv":
        names = [f"s{i}" for i in range(cols - 1)] + ["m0"]
        path.write_text(",".join(names) + "\n" + "\n".join(",".join(repr(float(v)) for v in row)
                                                           for row in X) + "\n")
    else:
        np.savez(path, sensors=X[:, :-1], motors=X[:, -1:])
        names = [f"s{i}" for i in range(cols - 1)] + ["m0"]
    # a CSV names the file's line too: the header is line 1, sample r on line r + 2
    where = rf"line {r + 2} \(sample {r}\)" if suffix == ".csv" else rf"sample {r}"
    with pytest.raises(StreamFileError, match=rf"at {where}, column '{names[c]}'"):
        read_stream(path)


@SOME
@given(dtype=st.sampled_from(["complex128", "U3", "S3", "bool", "M8[s]", "V8"]),
       shape=st.sampled_from([(4, 3), (5,), (2, 2, 2)]))
def test_npz_of_the_wrong_dtype_says_which(tmp_path, dtype, shape):
    path = tmp_path / "d.npz"
    np.savez(path, data=np.zeros(shape, dtype=dtype))
    expected = re.escape(f"(dtype {np.dtype(dtype)}); a stream needs real numbers")
    with pytest.raises(StreamFileError, match=rf"array 'data' holds .*{expected}"):
        read_stream(path, sensors="0", motors="1")


@SOME
@given(cut=st.integers(0, 2000))
def test_a_truncated_stream_file_is_a_stream_error(tmp_path, cut):
    path = write_stream(tmp_path / "s.npz", np.arange(600.0).reshape(200, 3), n_sensors=2)
    data = path.read_bytes()
    assume(cut < len(data))
    path.write_bytes(data[:cut])
    with pytest.raises(StreamFileError, match=str(path).replace(".", r"\.")):
        read_stream(path)


# ---------------------------------------------------------------------------------------------
# concept files


@pytest.fixture(scope="module")
def concept_file(tmp_path_factory):
    rng = np.random.default_rng(0)
    concepts = [Concept(id=i, center=rng.normal(size=(40, 3)), dims=(0, 8, 9), mu=0.5,
                        sigma=0.1, n=4, kind="sensorimotor", occurrences=[(10, 50)])
                for i in range(3)]
    path = tmp_path_factory.mktemp("concepts") / "lm.npz"
    save_concepts(path, concepts, config=LearnerConfig())
    return path


@SOME
@given(cut=st.integers(0, 10_000))
def test_a_truncated_concept_file_is_a_memory_file_error(concept_file, tmp_path, cut):
    data = concept_file.read_bytes()
    assume(cut < len(data))
    path = tmp_path / "cut.npz"
    path.write_bytes(data[:cut])
    with pytest.raises(MemoryFileError, match="cut.npz"):
        load_concepts(path)


@SOME
@given(blob=st.binary(max_size=300))
def test_random_bytes_are_not_a_concept_file(tmp_path, blob):
    path = tmp_path / "rand.npz"
    path.write_bytes(blob)
    with pytest.raises(MemoryFileError, match="rand.npz"):
        load_concepts(path)


def test_a_foreign_npz_is_not_a_concept_file(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.ones(3))
    with pytest.raises(MemoryFileError, match="not an smcl concept file"):
        load_concepts(tmp_path / "other.npz")


# ---------------------------------------------------------------------------------------------
# the command line


_BAD_NUMBER = st.one_of(st.sampled_from(["nan", "inf", "-inf", "0", "-0", "-1e300", "1e400",
                                         "-5"]),
                        st.text(alphabet="abc-+.e ", min_size=1, max_size=6))


@SOME
@given(flag=st.sampled_from(["--minutes", "--speed"]), value=_BAD_NUMBER)
def test_cli_run_refuses_bad_numbers_before_running(capsys, flag, value):
    from app.cli import main

    try:
        float(value)
    except ValueError:
        parsable = False
    else:
        parsable = True
    argv = ["run", "--headless", f"{flag}={value}"]
    if parsable:
        assert main(argv) == 2
        assert f"smcl run: error: {flag} must be positive" in capsys.readouterr().err
    else:
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        assert f"argument {flag}: invalid float value" in capsys.readouterr().err


@SOME
@given(argv=st.sampled_from([
    (["experiment", "--sessions", "0"], "sessions must be an integer >= 1"),
    (["experiment", "--workers", "0"], "workers must be an integer >= 1"),
    (["experiment", "--minutes", "nan"], "minutes must be a positive number"),
    (["experiment", "--seed", "-3"], "seed must be a non-negative integer"),
    (["learn", "nothing.npz"], "no such stream file"),
    (["learn", "x.parquet"], "unknown stream format '.parquet'"),
    (["run", "--headless", "--seed", "-1"], "--seed must be a non-negative integer"),
    (["view", "nothing.rrd"], "no such file"),
]))
def test_cli_errors_exit_2_and_say_why(tmp_path, monkeypatch, capsys, argv):
    from app.cli import main

    monkeypatch.chdir(tmp_path)
    args, message = argv
    assert main(list(args)) == 2
    err = capsys.readouterr().err
    assert f"smcl {args[0]}: error:" in err and message in err, err
    assert not list(tmp_path.iterdir())  # nothing written


# ---------------------------------------------------------------------------------------------
# bugs found in modules owned by others (strict xfail: they pass once fixed)


def test_a_huge_sample_is_rejected_and_the_learner_goes_on():
    """Found by this sweep (a sample of 1e155 broke the RSST's eigh for good); fixed in 532e603."""
    stream = planted_motifs(l_min=120, n_occurrences=3, seed=0).X
    learner = ConceptLearner(LearnerConfig())
    learner.process(stream[:500])
    twin = copy.deepcopy(learner)
    before = snapshot(learner)
    spike = stream[500].copy()
    spike[0] = 1e155
    with pytest.raises(InputError, match=re.escape("magnitude above 1e+100 at position (0,)")):
        learner.update(spike)
    assert snapshot(learner) == before
    learner.process(stream[500:1500])
    twin.process(stream[500:1500])
    assert snapshot(learner) == snapshot(twin)
    assert np.all(np.isfinite(learner.detector.last_scores))


def test_process_with_a_huge_row_consumes_nothing(warm):
    learner = copy.deepcopy(warm)
    before = snapshot(learner)
    X = np.zeros((10, N_DIMS))
    X[5, 2] = 1e200
    with pytest.raises(InputError, match="magnitude above 1e\\+100"):
        learner.process(X)
    assert snapshot(learner) == before


def test_a_corrupted_concept_file_is_a_memory_file_error(concept_file, tmp_path):
    data = concept_file.read_bytes()
    path = tmp_path / "flipped.npz"
    escaped = []
    with zipfile.ZipFile(concept_file) as zf:
        member = zf.infolist()[0]
    start = member.header_offset + 30 + len(member.filename) + len(member.extra)
    for pos in range(start, start + min(member.compress_size, 400), 3):
        flipped = bytearray(data)
        flipped[pos] ^= 0xFF
        path.write_bytes(bytes(flipped))
        try:
            load_concepts(path)
        except MemoryFileError:
            pass
        except Exception as exc:  # noqa: BLE001 - what escapes is the finding
            escaped.append(type(exc).__name__)
    assert not escaped, collections.Counter(escaped)


def test_a_concept_with_nan_is_refused(tmp_path):
    """Found by this sweep; fixed in efbfcf6 (load_long_term refuses non-finite concepts)."""
    center = np.zeros((30, 2))
    center[4, 1] = np.nan
    bad = Concept(id=0, center=center, dims=(0, 8), mu=0.1, sigma=0.01, n=4,
                  kind="sensorimotor", occurrences=[(0, 30)])
    path = save_concepts(tmp_path / "nan.npz", [bad], config=LearnerConfig())
    learner = ConceptLearner(LearnerConfig())
    concepts, _ = load_concepts(path)
    with pytest.raises(InputError, match="(?i)nan|finite"):
        learner.load_long_term(concepts)
    assert learner.long_term == []


def test_an_absurd_l_min_is_a_config_error():
    """Found by this sweep (l_min=10**13 validated, then numpy failed to allocate 291 TiB);
    fixed in efbfcf6 (l_max at most 1e6)."""
    with pytest.raises(ConfigError, match="l_max = 100000000000000 .* is beyond what the learner"):
        LearnerConfig(l_min=10**13)


def test_a_huge_wheel_is_a_config_error():
    from app.world import World, WorldConfig

    with pytest.raises(ConfigError, match="wheel_radius"):
        with World(WorldConfig(wheel_radius=1e300)) as world:
            world.reset(seed=0)
            world.step(np.array([1.0, 0.5]))


def test_dataclass_fields_of_concept_are_all_saved(concept_file):
    """Guard for the sweep above: a concept file round-trips every field of Concept."""
    concepts, _ = load_concepts(concept_file)
    names = {f.name for f in dataclasses.fields(Concept)}
    assert names <= set(vars(concepts[0]))
