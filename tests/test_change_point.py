import naive
import numpy as np
import pytest

from smcl import change_point
from smcl.change_point import RSST, ChangeDetector, ChangePoint, rsst
from smcl.config import LearnerConfig
from smcl.datasets.changes import change_f1, planted_changes, stationary_noise
from smcl.errors import InputError

PAPER = LearnerConfig(rsst_variant="paper")
CONFIGS = {
    "smcl": LearnerConfig(),  # shape_stride 4
    "smcl-exact": LearnerConfig(shape_stride=1),
    "smcl-stride3": LearnerConfig(shape_stride=3),
    "paper": PAPER,
}


def stream_vs_batch(X, config):
    """Feed X through RSST.update; return its scores and rsst()'s, rows 0 .. T-1-lag (the
    stream has not yet emitted the last `lag` samples)."""
    r = RSST(config, n_dims=X.shape[1])
    out = np.zeros(X.shape)
    for s, x in enumerate(X):
        v = r.update(x)
        if v is not None:
            out[s - r.lag] = v
    end = len(X) - r.lag
    return out[:end], rsst(X, config)[:end]


def structured(T=200, seed=4):
    """Planted changes plus the edge cases: an all-zero, a noise-free step, a constant column."""
    X, _ = planted_changes(T, 4, n_changes=1, min_gap=80, n_silent=1, n_noisy=1, seed=seed)
    step = np.where(np.arange(T) < T // 2, 0.5, 1.0)
    return np.column_stack([X, step, np.full(T, 0.3), np.zeros(T)])


# ------------------------------------------------------------------ fast == naive
@pytest.mark.parametrize("name", list(CONFIGS))
def test_fast_matches_naive_on_random_input(name):
    X = np.random.default_rng(7).normal(size=(110, 3))
    fast = rsst(X, CONFIGS[name])
    slow = naive.naive_rsst(X, CONFIGS[name])
    assert np.abs(fast).max() > 0
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ["smcl", "smcl-exact", "paper"])
def test_fast_matches_naive_on_structured_input(name):
    X = structured()
    fast = rsst(X, CONFIGS[name])
    slow = naive.naive_rsst(X, CONFIGS[name])
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-9)
    assert np.all(fast[:, -1] == 0)  # the all-zero column is silent throughout


def test_no_noise_floor_stays_finite_and_matches_naive():
    X = structured(T=170)  # silent, constant and noise-free step columns: 0/0 without a floor
    config = LearnerConfig(noise_floor=0.0, shape_stride=1)
    fast = rsst(X, config)
    assert np.all(np.isfinite(fast)) and fast.max() == pytest.approx(1.0)
    np.testing.assert_allclose(fast, naive.naive_rsst(X, config), rtol=0, atol=1e-9)


def test_edge_lengths_score_zero_and_match_naive():
    for T in (1, 5, 45, 46):  # 2 * (w + n - 1) = 46 samples are needed for the first score
        X = np.random.default_rng(T).normal(size=(T, 2))
        fast = rsst(X)
        assert fast.shape == (T, 2)
        np.testing.assert_allclose(fast, naive.naive_rsst(X), atol=1e-12)
    assert np.all(rsst(np.zeros((45, 2))) == 0)
    assert np.count_nonzero(rsst(np.random.default_rng(0).normal(size=(46, 1)))) == 1


# ------------------------------------------------------------------ streaming == batch
def test_streaming_equals_batch_after_many_updates():
    X, _ = planted_changes(2000, 10, n_changes=12, seed=11)
    for block in (32, 1, 7):
        streamed, batch = stream_vs_batch(X, LearnerConfig(stream_block=block))
        assert batch[-100:].max() > 0
        np.testing.assert_allclose(streamed, batch, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["smcl-stride3", "paper"])
def test_streaming_equals_batch_other_readings(name):
    X, _ = planted_changes(900, 5, n_changes=4, n_silent=1, n_noisy=1, seed=12)
    np.testing.assert_allclose(*stream_vs_batch(X, CONFIGS[name]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["smcl", "smcl-exact", "paper"])
def test_threaded_batch_equals_serial_bit_for_bit(name, monkeypatch):
    monkeypatch.setattr(change_point, "_usable_cpus", lambda: 2)  # threads even on one CPU
    X, _ = planted_changes(1500, 10, n_changes=6, seed=13)
    assert len(change_point._chunk_bounds(23, 1478, 10)) - 1 == 2  # two chunks, two threads
    threaded = rsst(X, CONFIGS[name], workers=2)
    assert threaded.max() > 0
    np.testing.assert_array_equal(threaded, rsst(X, CONFIGS[name], workers=1))


@pytest.mark.parametrize("name", ["smcl", "paper"])
def test_batch_does_not_depend_on_the_chunks(name, monkeypatch):
    """Bit for bit on our machine; up to rounding asserted (array alignment may steer SIMD)."""
    X, _ = planted_changes(1500, 10, n_changes=6, seed=14)
    whole = rsst(X, CONFIGS[name], workers=1)
    monkeypatch.setattr(change_point, "_CHUNK_CELLS", 970)  # 97 samples: no multiple of 4
    assert len(change_point._chunk_bounds(23, 1478, 10)) - 1 == 16
    np.testing.assert_allclose(rsst(X, CONFIGS[name], workers=1), whole, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rsst(X, CONFIGS[name], workers=2), whole, rtol=0, atol=1e-15)


@pytest.mark.parametrize("rho", [-np.inf, np.inf], ids=["all-eager", "all-lazy"])
def test_lazy_eigenvectors_change_no_score(rho, monkeypatch):
    """Noise-like windows get eigenvalues first and eigenvectors only once a score needs them:
    deciding so for no window or for every window gives the same scores (to rounding: eigvalsh
    and eigh round differently), in the batch and in the stream."""
    X, _ = planted_changes(1200, 10, n_changes=6, seed=15)
    default = rsst(X)
    monkeypatch.setattr(change_point, "_EAGER_RHO", rho)
    routed = rsst(X)
    np.testing.assert_allclose(routed, default, rtol=0, atol=1e-12)
    streamed, batch = stream_vs_batch(X, LearnerConfig())
    np.testing.assert_allclose(streamed, batch, rtol=0, atol=1e-12)


def test_workers_must_be_positive():
    with pytest.raises(InputError, match="workers"):
        rsst(np.zeros((100, 2)), workers=0)


@pytest.mark.parametrize("block", [1, 16])
def test_lag_is_where_the_first_score_appears(block):
    c = LearnerConfig(hankel_gap=2, stream_block=block)
    r = RSST(c, n_dims=1)
    w, n, g = c.hankel_window, c.hankel_columns, c.hankel_gap
    assert r.lag == g + w + n - 2 + block - 1
    first = next(s for s in range(200) if r.update([np.sin(s)]) is not None)
    assert first - r.lag == w + n - 1  # the first sample with a full past Hankel matrix


def test_state_does_not_grow():
    r = RSST()
    rng = np.random.default_rng(0)

    def size():
        return sum(a.nbytes for a in (r._buf, r._runmax, r._out, *r._ring.values(),
                                      *r._lent.values()))

    for _ in range(100):
        r.update(rng.normal(size=10))
    before = size()
    for _ in range(600):
        r.update(rng.normal(size=10))
    assert size() == before


# ------------------------------------------------------------------ scores
def test_scores_lie_in_unit_interval_at_any_scale():
    rng = np.random.default_rng(3)
    X = rng.standard_cauchy(size=(600, 4))
    for scale in (1e-6, 1.0, 1e6):
        for config in (LearnerConfig(), PAPER):
            S = rsst(X * scale, config)
            assert np.all(np.isfinite(S)) and S.min() >= 0 and S.max() <= 1
            # fluctuations far below noise_floor (0.05 signal units) are noise to "smcl"
            small = scale < 1 and config.rsst_variant == "smcl"
            assert (S.max() < 0.01) if small else (S.max() > 0.5)


def test_silent_windows_score_zero_and_announce_nothing():
    X = np.zeros((500, 10))
    X[:, 3] = np.random.default_rng(0).normal(scale=0.05, size=500)
    for config in (LearnerConfig(), PAPER):
        S = rsst(X, config)
        assert np.all(S[:, [0, 1, 2, 4, 5, 6, 7, 8, 9]] == 0)
    assert ChangeDetector().process(X) == []  # stationary noise beside silence: no change
    assert ChangeDetector().process(np.zeros((400, 10))) == []


def test_sensor_waking_up_is_announced_at_the_onset():
    X = np.zeros((500, 10))
    X[200:300, 4] = 0.8 + np.random.default_rng(1).normal(scale=0.05, size=100)
    X[350:370, 7] = 0.5  # a short, noise-free bump: onset only (offset inside refractory)
    found = ChangeDetector().process(X)
    assert [cp.dims for cp in found] == [(4,), (4,), (7,)]  # onset, offset, onset
    assert all(abs(cp.t - t) <= 2 for cp, t in zip(found, (200, 300, 350), strict=True)), found


# ------------------------------------------------------------------ detection
def test_planted_changes_are_found_at_noise_005():
    """F1 >= 0.9 within +-12 samples, level/frequency/amplitude/trend mixed, 3 silent and 2
    noise-only dimensions out of 10."""
    results = []
    for seed in (21, 22):
        X, truth = planted_changes(2000, 10, n_changes=12, noise=0.05, seed=seed)
        found = [cp.t for cp in ChangeDetector().process(X)]
        results.append(change_f1(truth, found, tolerance=12))
    precision, recall, f1 = np.mean(results, axis=0)
    assert f1 >= 0.9, results


def test_false_alarm_rate_on_stationary_noise_is_low():
    """Stationary zero-mean noise, noise around a level, noisy sines and silent dimensions:
    at most 1 announcement in 3000 samples (measured by bench_change_point: 0 in 30,000)."""
    X, _ = stationary_noise(3000, 10, noise=0.05, seed=5)
    found = ChangeDetector().process(X)
    assert len(found) <= 1, found


def test_announcements_name_the_dimensions_that_changed():
    rng = np.random.default_rng(2)
    X = rng.normal(scale=0.05, size=(700, 10))
    X[300:, 2] += 1.0
    X[303:, 6] -= 0.8
    X[500:, 8] += 0.9
    found = ChangeDetector().process(X)
    assert [cp.dims for cp in found] == [(2, 6), (8,)]
    assert abs(found[0].t - 300) <= 4 and abs(found[1].t - 500) <= 3
    assert all(isinstance(cp, ChangePoint) and 0.5 < cp.score <= 1 for cp in found)


def test_one_long_excursion_is_one_change_and_other_dims_stay_armed():
    rng = np.random.default_rng(4)
    X = rng.normal(scale=0.05, size=(800, 10))
    X[300:, 1] += 0.03 * np.arange(500)  # a trend starts at 300 and never stops
    X[400:, 5] += 1.0  # a level change in another dimension inside dim 1's refractory period
    found = ChangeDetector(LearnerConfig(refractory=200)).process(X)
    assert [cp.dims for cp in found] == [(1,), (5,)]
    assert abs(found[0].t - 300) <= 12 and abs(found[1].t - 400) <= 3


@pytest.mark.parametrize("config", [
    LearnerConfig(),
    LearnerConfig(stream_block=1, change_window=3),
    LearnerConfig(stream_block=7, change_window=1, refractory=5, peak_window=3),
    LearnerConfig(stream_block=16, change_window=9, refractory=200, change_threshold=0.3),
], ids=["default", "block1", "block7", "block16"])
def test_announcer_is_its_per_sample_twin(config):
    """The aggregates, computed a block of RSST's scores at a time, and the announcements:
    those of the announcer one sample at a time in numpy (tests/_naive_rsst.py), bit for bit,
    on planted changes and a long excursion."""
    from _naive_rsst import NaiveAnnouncer

    X, _ = planted_changes(1500, 6, n_changes=8, min_gap=100, n_silent=1, seed=12)
    X[900:, 2] += 0.02 * np.arange(600)
    det, twin = ChangeDetector(config, n_dims=6), NaiveAnnouncer(config, 6)
    announced = 0
    for s, x in enumerate(X):
        cp = det.update(x)
        if det.last_scored_t != (s - det.rsst.lag if s - det.rsst.lag >= det.rsst._span
                                 else None):
            raise AssertionError(f"sample {s}: scored {det.last_scored_t}")
        if det.last_scored_t is None:
            assert cp is None
            continue
        want = twin.step(det.last_scores, det.last_scored_t)
        assert det.last_aggregate.tobytes() == twin.aggregate.tobytes()
        assert (None if cp is None else (cp.t, cp.dims, cp.score)) == want
        announced += cp is not None
    assert announced >= 5


def test_announcements_come_within_the_lag():
    X, _ = planted_changes(900, 10, n_changes=5, seed=8)
    det = ChangeDetector()
    for s, x in enumerate(X):
        cp = det.update(x)
        if cp is not None:
            assert 0 < s - cp.t <= det.lag
        if det.last_scored_t is not None:
            assert det.last_scored_t == s - det.rsst.lag
            assert det.last_scores.shape == det.last_aggregate.shape == (10,)


# ------------------------------------------------------------------ bad input
BAD = [
    [1e155] + [0.0] * 9,  # finite, but its square overflows
    [np.nan] + [0.0] * 9,
    [0.0] * 9 + [np.inf],
    [0.0] * 9,
    [0.0] * 11,
    ["a"] * 10,
    [[0.0] * 10, [0.0] * 10],
    None,
]


@pytest.mark.parametrize("bad", BAD,
                         ids=["huge", "nan", "inf", "short", "long", "str", "2d", "none"])
def test_bad_input_is_named_and_leaves_the_state_untouched(bad):
    X, _ = planted_changes(420, 10, n_changes=2, min_gap=130, seed=9)
    clean, dirty = ChangeDetector(), ChangeDetector()
    got_clean, got_dirty = [], []
    for s, x in enumerate(X):
        if s in (30, 200):
            with pytest.raises(InputError) as err:
                dirty.update(bad)
            assert isinstance(err.value, ValueError) and "sample" in str(err.value)
        got_clean.append(clean.update(x))
        got_dirty.append(dirty.update(x))
        if clean.last_scores is not None:
            np.testing.assert_array_equal(clean.last_scores, dirty.last_scores)
    assert got_clean == got_dirty and any(got_clean)


def test_bad_batches_are_rejected_whole():
    with pytest.raises(InputError, match="non-finite"):
        rsst(np.array([[0.0, np.nan]] * 60))
    det = ChangeDetector()
    with pytest.raises(InputError, match="shape"):
        det.process(np.zeros((50, 9)))
    assert det.rsst.n_seen == 0


def test_strided_subspaces_find_the_exact_change_points():
    """shape_stride 4 (default) approximates the exact transform (stride 1) by lending each
    window's subspace to the next 3. Measured over 6 streams: 67 of 70 detections within 3
    samples of an exact one, counts within 1. Asserted: >= 90 % within 3, counts within 1."""
    near, total = 0, 0
    for seed in (31, 33):
        X, _ = planted_changes(2000, 10, n_changes=10, seed=seed)
        approx = [cp.t for cp in ChangeDetector().process(X)]
        exact = [cp.t for cp in ChangeDetector(LearnerConfig(shape_stride=1)).process(X)]
        assert abs(len(approx) - len(exact)) <= 1 and exact
        near += sum(min(abs(a - e) for e in exact) <= 3 for a in approx)
        total += len(approx)
    assert near >= 0.9 * total
