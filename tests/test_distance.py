import numpy as np
import pytest
from naive import (
    naive_sliding_distance,
    naive_subsequence_distances,
    naive_subsequence_extrema,
)

from smcl.distance import (
    mean_distance,
    pointwise_distance,
    sliding_distance,
    subsequence_extrema,
)
from smcl.errors import InputError


def _check(a, b, m, **kw):
    fast = subsequence_extrema(a, b, m, **kw)
    d_min, i, j, d_max = naive_subsequence_extrema(a, b, m, **kw)
    full = naive_subsequence_distances(a, b, m)
    scale = max(1.0, float(np.max(full)))
    assert fast.d_max == pytest.approx(d_max, rel=1e-9, abs=1e-12 * scale)
    if np.isinf(d_min):
        assert np.isinf(fast.d_min) and (fast.i, fast.j) == (-1, -1)
        return
    # the returned pair is allowed, its distance is exact, and no allowed pair beats it by more
    # than float32 rounding of the sums
    assert fast.d_min == pytest.approx(full[fast.i, fast.j], rel=1e-9, abs=1e-12)
    assert fast.d_min <= d_min + 1e-5 * scale
    if kw.get("exclude") is not None:
        lo, hi = kw["exclude"]
        assert not lo < fast.j - fast.i < hi
    for key, idx in (("allowed_a", fast.i), ("allowed_b", fast.j)):
        if kw.get(key) is not None:
            assert kw[key][idx]


@pytest.mark.parametrize("seed", range(12))
def test_extrema_agree_with_naive_on_random_input(seed):
    rng = np.random.default_rng(seed)
    na, nb = rng.integers(1, 80, size=2)
    m = int(rng.integers(1, min(na, nb) + 1))
    a = rng.standard_normal(na) * rng.uniform(0.1, 10) + rng.uniform(-50, 50)
    b = rng.standard_normal(nb) * rng.uniform(0.1, 10) + rng.uniform(-50, 50)
    _check(a, b, m)
    _check(a, b, m, exclude=(int(rng.integers(-30, 1)), int(rng.integers(1, 30))))
    _check(a, b, m, allowed_a=rng.random(na - m + 1) > 0.5, allowed_b=rng.random(nb - m + 1) > 0.3)


def test_exact_ties_go_to_the_first_pair_in_row_major_order():
    a = np.array([0.0, 1.0, 0.0, 1.0, 0.0, 1.0])
    b = np.array([5.0, 0.0, 1.0, 9.0, 0.0, 1.0])
    r = subsequence_extrema(a, b, 2)
    assert (r.d_min, r.i, r.j) == (0.0, 0, 1)


def test_band_exclusion_on_overlapping_windows_skips_the_trivial_match():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(300)
    a, b = x[:200], x[50:250]  # b starts 50 samples later in the same stream
    trivial = subsequence_extrema(a, b, 10)
    assert trivial.d_min == 0.0 and trivial.i - trivial.j == 50
    lo, hi = -50 - 20, -50 + 20  # forbid |stream offset| < 20
    _check(a, b, 10, exclude=(lo, hi))
    assert subsequence_extrema(a, b, 10, exclude=(lo, hi)).d_min > 0


def test_long_series_agree_with_the_full_matrix():
    rng = np.random.default_rng(7)
    a = np.cumsum(rng.standard_normal(700))
    b = np.cumsum(rng.standard_normal(650))
    _check(a, b, 24, exclude=(-100, 40), allowed_a=np.arange(677) % 7 != 0)


@pytest.mark.parametrize("case", ["both", "one", "equal"])
def test_constant_signals(case):
    a = np.full(30, 2.0)
    b = {"both": np.full(25, -1.0), "one": np.sin(np.arange(25.0)), "equal": np.full(25, 2.0)}[case]
    _check(a, b, 5)
    _check(a, b, 5, allowed_b=np.zeros(21, dtype=bool))


def test_length_one():
    _check(np.array([1.0]), np.array([3.0]), 1)
    _check(np.array([1.0, 2.0]), np.array([3.0]), 1)


def test_nothing_allowed_gives_inf():
    r = subsequence_extrema(np.arange(5.0), np.arange(5.0), 2, allowed_a=np.zeros(4, bool))
    assert np.isinf(r.d_min) and (r.i, r.j) == (-1, -1) and r.d_max > 0


@pytest.mark.parametrize(
    "a, b, m",
    [
        (np.array([1.0, np.nan, 2.0]), np.ones(3), 2),
        (np.ones(3), np.array([1.0, np.inf, 2.0]), 2),
        (np.ones(3), np.ones(3), 4),
        (np.ones(3), np.ones(3), 0),
        (np.ones(3), np.ones(3), 1.5),
        (np.ones((3, 2)), np.ones(3), 2),
        (np.array([]), np.ones(3), 1),
        (np.array(["a", "b"]), np.ones(3), 1),
    ],
)
def test_bad_input_is_rejected(a, b, m):
    with pytest.raises(InputError):
        subsequence_extrema(a, b, m)


@pytest.mark.parametrize("seed", range(4))
def test_sliding_distance_agrees_with_naive(seed):
    rng = np.random.default_rng(seed)
    window = rng.standard_normal((int(rng.integers(5, 200)), int(rng.integers(1, 4)))) + 3
    length = int(rng.integers(1, len(window) + 1))
    center = rng.standard_normal((length, window.shape[1])) + 3
    np.testing.assert_allclose(
        sliding_distance(window, center), naive_sliding_distance(window, center), atol=1e-9
    )


def test_sliding_distance_finds_a_planted_copy_exactly():
    rng = np.random.default_rng(0)
    window = rng.standard_normal((400, 2))
    profile = sliding_distance(window, window[123:173])
    assert int(np.argmin(profile)) == 123 and profile[123] == pytest.approx(0.0, abs=1e-9)


def test_pointwise_distance_is_the_definition():
    x = np.array([[0.0, 1.0], [2.0, 2.0]])
    y = np.array([[1.0, 1.0], [0.0, 5.0]])
    np.testing.assert_array_equal(pointwise_distance(x, y), [1.0, 13.0])
    assert mean_distance(x, y) == 7.0
    with pytest.raises(InputError):
        pointwise_distance(x, y[:1])
    with pytest.raises(InputError):
        sliding_distance(np.ones((3, 1)), np.ones((4, 1)))


@pytest.mark.parametrize("seed", range(8))
def test_sparse_kernel_of_motif_discovery_agrees_with_naive(seed):
    """The CMD path: exact minima over allowed pairs, d_max an upper bound within a few %."""
    from numpy.lib.stride_tricks import sliding_window_view

    from smcl.distance import _sparse_row_minima

    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(40, 160)), int(rng.integers(2, 8))
    a, b = np.zeros(n), np.full(n, float(rng.choice([0.0, 1.0])))
    for x in (a, b):  # a silent sensor with two bumps, or a cruising motor with two dips
        for _ in range(2):
            w = int(rng.integers(5, 20))
            s = int(rng.integers(0, n - w))
            x[s : s + w] += np.hanning(w) * rng.uniform(0.5, 2)
        x += 1e-3 * rng.standard_normal(n)
    ok_a = sliding_window_view(a, m).std(axis=1) > 0.1 * a.std()
    ok_b = sliding_window_view(b, m).std(axis=1) > 0.1 * b.std()
    exclude = (int(rng.integers(-30, 0)), int(rng.integers(1, 30))) if seed % 2 else None
    d_rows, best_j, d_max = _sparse_row_minima(a, b, m, exclude, ok_a, ok_b)
    d_min, i, j, exact_max = naive_subsequence_extrema(
        a, b, m, exclude=exclude, allowed_a=ok_a, allowed_b=ok_b
    )
    full = naive_subsequence_distances(a, b, m)
    k = int(np.argmin(d_rows))
    if np.isinf(d_min):
        assert np.isinf(d_rows[k])
    else:
        assert d_rows[k] == pytest.approx(full[k, best_j[k]], rel=1e-9, abs=1e-12)
        assert d_rows[k] == pytest.approx(d_min, rel=1e-9, abs=1e-15)  # exact, not float32's
        assert ok_a[k] and ok_b[best_j[k]]
    assert exact_max - 1e-9 <= d_max <= 1.1 * exact_max + 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_band_of_the_sparse_kernel_is_the_lag_mask(seed):
    """`_fill_band_at` bans exactly the pairs with lo < j - i < hi among the allowed ones."""
    from smcl.distance import _fill_band_at

    rng = np.random.default_rng(seed)
    rows = np.flatnonzero(rng.random(90) < 0.6)
    cols = np.flatnonzero(rng.random(120) < 0.5)
    lo = int(rng.integers(-60, 20))
    hi = lo + int(rng.integers(2, 50))
    g = np.zeros((rows.size, cols.size), dtype=np.float32)
    _fill_band_at(g, rows, cols, (lo, hi), -np.inf)
    lag = cols[None, :] - rows[:, None]
    np.testing.assert_array_equal(np.isinf(g), (lag > lo) & (lag < hi))


def test_the_kernel_runs_blas_on_one_thread_and_restores_it():
    """Inside `one_blas_thread` numpy's OpenBLAS (where found) runs one thread; after, as before."""
    from smcl.distance import _openblas_controls, one_blas_thread

    controls = _openblas_controls()
    if controls is None:
        pytest.skip("numpy's BLAS is not an OpenBLAS this process can reach")
    get, _ = controls
    before = get()
    with one_blas_thread():
        assert get() == 1
        with one_blas_thread():
            assert get() == 1
        assert get() == 1
    assert get() == before


def _stream_with_near_ties(rng, n):
    """A sensor-like series: levels held with tiny noise and a repeated bump (near-equal pairs)."""
    x = np.repeat(rng.choice([0.0, 0.3, 0.31, 1.0], size=n // 40 + 1), 40)[:n]
    bump = np.hanning(30) * 0.8
    for s in rng.choice(n - 30, size=4, replace=False):
        x[s : s + 30] += bump
    return x + 1e-7 * rng.standard_normal(n)


def _naive_row_minima(a, b, m, band, ok_a, ok_b):
    full = naive_subsequence_distances(a, b, m)
    lag = np.arange(full.shape[1])[None, :] - np.arange(full.shape[0])[:, None]
    allowed = ok_a[:, None] & ok_b[None, :]
    if band is not None:
        allowed &= ~((band[0] < lag) & (lag < band[1]))
    return np.where(allowed, full, np.inf).min(axis=1), full


@pytest.mark.parametrize("seed", range(6))
def test_motif_kernel_row_minima_are_exact_despite_near_ties(seed):
    """Every allowed row's minimum is the exact one, its column a pair at that distance."""
    from numpy.lib.stride_tricks import sliding_window_view

    from smcl.distance import _sparse_row_minima

    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(150, 400)), int(rng.integers(4, 12))
    a, b = _stream_with_near_ties(rng, n), _stream_with_near_ties(rng, n)
    ok_a = sliding_window_view(a, m).std(axis=1) > 1e-6
    ok_b = sliding_window_view(b, m).std(axis=1) > 1e-6
    ok_a |= rng.random(ok_a.size) < 0.3  # some steady levels take part too
    ok_b |= rng.random(ok_b.size) < 0.3
    band = (int(rng.integers(-40, 0)), int(rng.integers(1, 40))) if seed % 2 else None
    d_rows, best_j, _ = _sparse_row_minima(a, b, m, band, ok_a, ok_b)
    expected, full = _naive_row_minima(a, b, m, band, ok_a, ok_b)
    rows = np.flatnonzero(ok_a)
    np.testing.assert_allclose(d_rows[rows], expected[rows], rtol=1e-9, atol=1e-15)
    finite = rows[np.isfinite(expected[rows])]
    np.testing.assert_allclose(full[finite, best_j[finite]], expected[finite], rtol=1e-9,
                               atol=1e-15)
    assert ok_b[best_j[finite]].all()


def test_motif_kernel_exact_ties_go_to_the_smallest_column():
    """Integer data: distances are exact in any order of summation, so ties are real."""
    from smcl.distance import _sparse_row_minima

    a = np.array([0, 1, 0, 1, 0, 1, 0, 1, 5, 5], dtype=float)
    b = np.array([7, 0, 1, 0, 1, 0, 1, 9, 0, 1], dtype=float)
    m = 2
    ok_a, ok_b = np.ones(a.size - m + 1, bool), np.ones(b.size - m + 1, bool)
    d_rows, best_j, _ = _sparse_row_minima(a, b, m, None, ok_a, ok_b)
    expected, full = _naive_row_minima(a, b, m, None, ok_a, ok_b)
    np.testing.assert_array_equal(d_rows, expected)
    first = np.array([int(np.flatnonzero(full[i] == expected[i])[0]) for i in range(full.shape[0])])
    np.testing.assert_array_equal(best_j, first)


def test_motif_kernel_results_do_not_depend_on_how_the_products_are_cut(monkeypatch):
    """Float32 rounding changes with the product's shape; the exact results may not."""
    import smcl.distance as distance

    rng = np.random.default_rng(11)
    a, b = _stream_with_near_ties(rng, 700), _stream_with_near_ties(rng, 700)
    ok_a = rng.random(700 - 16 + 1) < 0.7
    ok_b = rng.random(700 - 16 + 1) < 0.7
    ref = distance._sparse_row_minima(a, b, 16, (-30, 30), ok_a, ok_b)
    for rows in (1, 7, 64):
        monkeypatch.setattr(distance, "_BLOCK_ROWS", rows)
        out = distance._sparse_row_minima(a, b, 16, (-30, 30), ok_a, ok_b)
        np.testing.assert_array_equal(out[0], ref[0])
        np.testing.assert_array_equal(out[1][np.isfinite(ref[0])], ref[1][np.isfinite(ref[0])])
        assert out[2] == ref[2]


@pytest.mark.parametrize("seed", range(4))
def test_motif_kernel_wanted_rows_and_d_n_as_from_every_row(seed):
    """Without d_max and with only a span of rows wanted: the same d_n, the same seed."""
    from smcl.distance import MotifColumns, motif_extrema

    rng = np.random.default_rng(seed)
    n, m = 600, 12
    a, b = _stream_with_near_ties(rng, n), _stream_with_near_ties(rng, n)
    ok_a, ok_b = rng.random(n - m + 1) < 0.6, rng.random(n - m + 1) < 0.6
    band = (-40, 40)
    full, full_j, d_n, _ = motif_extrema(a, ok_a, MotifColumns(b, ok_b, m, band, want_max=True))
    wanted = np.zeros(n - m + 1, bool)
    wanted[250:330] = True
    for all_wanted in (True, False):
        d_rows, best_j, d_min, d_max = motif_extrema(a, ok_a, MotifColumns(b, ok_b, m, band),
                                                     wanted=wanted, all_wanted=all_wanted)
        assert np.isnan(d_max)
        assert d_min == d_n == full[np.isfinite(full)].min()
        span = np.where(wanted, d_rows, np.inf)
        seed_row = int(np.argmin(span))
        assert seed_row == int(np.argmin(np.where(wanted, full, np.inf)))
        assert span[seed_row] == full[seed_row] and best_j[seed_row] == full_j[seed_row]
        if all_wanted:
            np.testing.assert_array_equal(d_rows[wanted & ok_a], full[wanted & ok_a])


def test_a_window_of_w_remembers_rows_across_later_windows():
    """Kept `MotifColumns` (as W keeps them): the same answers as computing afresh each time."""
    from smcl.distance import MotifColumns, motif_extrema

    rng = np.random.default_rng(4)
    stream = _stream_with_near_ties(rng, 3000)
    m, length, band = 12, 600, (-50, 50)
    b = stream[:length]
    ok = rng.random(stream.size) < 0.7  # by stream position
    kept = MotifColumns(b, ok[: length - m + 1], m, band, start=0)
    wanted = np.zeros(length - m + 1, bool)
    wanted[260:340] = True
    for start in (100, 180, 260, 420, 430, 900, 1500):
        a = stream[start : start + length]
        ok_a = ok[start : start + length - m + 1]
        fresh = MotifColumns(b, ok[: length - m + 1], m, band, start=0)
        got = motif_extrema(a, ok_a, kept, start=start, wanted=wanted, all_wanted=False)
        expected = motif_extrema(a, ok_a, fresh, start=start, wanted=wanted, all_wanted=False)
        np.testing.assert_array_equal(got[0], expected[0])
        finite = np.isfinite(expected[0])
        np.testing.assert_array_equal(got[1][finite], expected[1][finite])
        assert got[2] == expected[2]


def test_row_table_rebase_keeps_what_overlaps_and_clears_the_rest():
    """`RowTable.rebase` (views moved over longer buffers): every field is what a table made
    anew for the positions, with the old entries copied where the two overlap, would hold;
    forwards, backwards, longer and shorter."""
    from smcl.distance import RowTable

    rng = np.random.default_rng(8)
    for _ in range(100):
        table, fields, first = RowTable(), {}, 0
        for _ in range(25):
            n = int(rng.choice([60, 60, 60, 30, 150]))
            step = int(rng.integers(0, 200))
            new_first = first + step if rng.random() < 0.75 else max(0, first - step)
            lo, hi = max(first, new_first), min(first + len(fields.get("known", ())),
                                                  new_first + n)
            for name, dtype in RowTable._FIELDS:
                expected = np.zeros(n, dtype=dtype)
                if hi > lo:
                    expected[lo - new_first : hi - new_first] = \
                        fields[name][lo - first : hi - first]
                fields[name] = expected
            first = new_first
            assert table.rebase(first, n) is table and table.first == first
            for name, dtype in RowTable._FIELDS:
                got = getattr(table, name)
                assert got.dtype == np.dtype(dtype)
                np.testing.assert_array_equal(got, fields[name])
                at = rng.integers(0, n, 8)
                value = rng.random(8) * 3 if got.dtype.kind == "f" else rng.integers(0, 2, 8)
                got[at] = value
                fields[name][at] = value


@pytest.mark.parametrize("kind", ["near_ties", "walk", "noise"])
def test_motif_kernel_one_seed_from_a_wide_span_against_the_naive_twin(kind):
    """One seed wanted from a wide span: d_n, the smallest wanted minimum, the rows holding it
    and their pairs as the naive twin's."""
    from smcl.distance import MotifColumns, motif_extrema

    rng = np.random.default_rng(11)
    n, m = 700, 12
    for _ in range(4):
        if kind == "near_ties":
            a, b = _stream_with_near_ties(rng, n), _stream_with_near_ties(rng, n)
        elif kind == "walk":
            a, b = np.cumsum(rng.standard_normal((2, n)), axis=1)
        else:
            a, b = rng.standard_normal((2, n))
        ok_a, ok_b = rng.random(n - m + 1) < 0.8, rng.random(n - m + 1) < 0.8
        band = (-30, 30)
        full, matrix = _naive_row_minima(a, b, m, band, ok_a, ok_b)
        wanted = np.zeros(n - m + 1, bool)
        wanted[100:500] = True
        d_rows, best_j, d_min, _ = motif_extrema(a, ok_a, MotifColumns(b, ok_b, m, band),
                                                 wanted=wanted, all_wanted=False)
        assert d_min == pytest.approx(full[np.isfinite(full)].min(), rel=1e-9, abs=1e-12)
        span = np.where(wanted & ok_a, full, np.inf)
        best = span.min()
        at = np.flatnonzero(np.isfinite(d_rows))
        assert at.size and np.all(d_rows[at] == d_rows[at][0])
        assert d_rows[at][0] == pytest.approx(best, rel=1e-9, abs=1e-12)
        assert set(at.tolist()) <= set(np.flatnonzero(span <= best * (1 + 1e-9) + 1e-12).tolist())
        for i in at:
            assert full[i] == pytest.approx(d_rows[i], rel=1e-9, abs=1e-12)
            assert matrix[i, best_j[i]] == pytest.approx(d_rows[i], rel=1e-9, abs=1e-12)
            assert ok_b[best_j[i]] and not band[0] < best_j[i] - i < band[1]


@pytest.mark.parametrize("kind", ["walk", "levels"])
def test_motif_kernel_runs_of_columns_give_every_pair_s_answers(kind):
    """`_scan_below` (runs of columns by mean, rows cut into tiles) and `resolve_min` over runs:
    with a kept window met by later overlapping windows (rows whose runs fell short are
    computed again), the same seeds, d_n and pairs as the full kernel (every pair: want_max)
    and as the naive twin, bit for bit against the former."""
    from smcl.distance import MotifColumns, motif_extrema

    rng = np.random.default_rng(7)
    m, length, band = 12, 500, (-40, 40)
    if kind == "walk":  # means far apart: short runs
        stream = np.cumsum(rng.standard_normal(2600)) * 0.3
    else:  # a few held levels with noise: runs of one level, ties between levels
        stream = np.repeat(rng.choice([0.0, 1.0, 1.02, 3.0], size=66), 40)[:2600]
        stream = stream + 0.05 * rng.standard_normal(2600)
    ok = rng.random(stream.size) < 0.8
    b = stream[:length]
    kept = MotifColumns(b, ok[: length - m + 1], m, band, start=0)
    wanted = np.zeros(length - m + 1, bool)
    wanted[200:300] = True
    for start in (60, 120, 200, 330, 340, 800, 1700):
        a = stream[start : start + length]
        ok_a = ok[start : start + length - m + 1]
        got = motif_extrema(a, ok_a, kept, start=start, wanted=wanted, all_wanted=False)
        full, full_j, d_n, _ = motif_extrema(
            a, ok_a, MotifColumns(b, ok[: length - m + 1], m, band, want_max=True, start=0),
            start=start)
        assert got[2] == d_n
        span = np.where(wanted & ok_a, full, np.inf)
        at = np.flatnonzero(np.isfinite(got[0]))
        if not np.isfinite(span.min()):
            assert at.size == 0
            continue
        np.testing.assert_array_equal(at, np.flatnonzero(span == span.min()))
        np.testing.assert_array_equal(got[0][at], full[at])
        np.testing.assert_array_equal(got[1][at], full_j[at])
        shift = start  # the band in this pair's indices
        naive, _ = _naive_row_minima(a, b, m, (band[0] + shift, band[1] + shift), ok_a,
                                     ok[: length - m + 1])
        assert d_n == pytest.approx(naive[np.isfinite(naive)].min(), rel=1e-9, abs=1e-12)
        assert got[0][at][0] == pytest.approx(np.where(wanted, naive, np.inf).min(),
                                              rel=1e-9, abs=1e-12)


def test_subsequence_views_are_sliding_window_views():
    """`_windows` (the ndarray constructor on the base buffer) gives sliding_window_view's rows."""
    from numpy.lib.stride_tricks import sliding_window_view

    from smcl.distance import _windows

    x = np.random.default_rng(3).standard_normal((300, 6))
    for series in (x[:, 2], x[7:, 4], np.ascontiguousarray(x[:, 1]), x[:, 3] * 2.0, x[::2, 0],
                   x[::-1, 5], np.arange(40.0)):
        got = _windows(series, 24)
        np.testing.assert_array_equal(got, sliding_window_view(series, 24))
        assert not got.flags.writeable


def test_band_mask_is_the_lag_test_in_either_width():
    """`_in_band` (int16 lags where they fit, else int32) is ``lo < col - row < hi``.

    None only when no pair lies in the band.
    """
    from smcl.distance import _in_band

    rng = np.random.default_rng(5)
    # (first row, lo, columns near the band): int16, int16, int32 (columns past 2**14), int32
    # (rows past 2**14), and windows that lie apart
    for row0, lo, near in ((0, -60, False), (0, 500, False), (0, 40000, True),
                           (20000, 100, True), (0, 5000, False)):
        hi = lo + 121
        rows = row0 + rng.integers(0, 2400, size=(3, 32))
        cols = rng.integers(0, 2400, size=(3, 70))
        if near:
            cols = rows[:, :1] + lo + rng.integers(-150, 150, size=(3, 70))
        lag = cols[:, None, :] - rows[:, :, None]
        for got, expected in ((_in_band(cols, rows, lo, hi), (lag > lo) & (lag < hi)),
                              (_in_band(cols[0], rows[0], lo, hi),
                               (lag[0] > lo) & (lag[0] < hi))):
            if lo == 5000:
                assert got is None and not expected.any()
            else:
                assert expected.any()
                np.testing.assert_array_equal(got, expected)


def test_dimensions_together_give_each_dimension_s_answers():
    """`motif_extrema_many` over several dimensions: each one's `motif_extrema`, kept tables too.

    The dimensions differ in how far their rows reach (one flat but for noise: wide runs, one
    moving: narrow runs, one whose rows may not pair at all), so the batched scan meets runs of
    every width, and windows of W are kept across later windows as in CMD.
    """
    from smcl.distance import MotifColumns, motif_extrema, motif_extrema_many

    rng = np.random.default_rng(8)
    m, length, band = 12, 500, (-50, 50)
    streams = [_stream_with_near_ties(rng, 2500), np.cumsum(rng.standard_normal(2500)),
               1e-3 * rng.standard_normal(2500), _stream_with_near_ties(rng, 2500)]
    ok = rng.random((len(streams), 2500)) < 0.7
    ok[2, :] = rng.random(2500) < 0.02  # hardly a row may pair
    n_sub = length - m + 1

    def columns():
        return [MotifColumns(s[:length], o[:n_sub], m, band, start=0)
                for s, o in zip(streams, ok, strict=True)]

    together, alone = columns(), columns()
    wanted = np.zeros(n_sub, bool)
    wanted[200:280] = True
    for start in (90, 170, 240, 400, 1300):
        dims = [(s[start : start + length], o[start : start + n_sub], c, None, None)
                for s, o, c in zip(streams, ok, together, strict=True)]
        got = motif_extrema_many(dims, start=start, wanted=wanted, all_wanted=False)
        for (a, ok_a, _, _, _), c, g in zip(dims, alone, got, strict=True):
            e = motif_extrema(a, ok_a, c, start=start, wanted=wanted, all_wanted=False)
            np.testing.assert_array_equal(g[0], e[0])
            finite = np.isfinite(e[0])
            np.testing.assert_array_equal(g[1][finite], e[1][finite])
            assert g[2] == e[2]


def test_rows_made_together_are_each_dimension_s_own():
    """`_units` (every dimension's rows in its columns' unit at once) gives `_Rows`' arrays.

    Bit for bit, for strided columns of one window, with a flat stretch; a series of another
    length or dtype is left to `_Rows` alone.
    """
    from smcl.distance import MotifColumns, _Rows, _units

    rng = np.random.default_rng(11)
    x = rng.standard_normal((700, 6)) * rng.random(6) * 5 + rng.standard_normal(6)
    x[100:300, 3] = 0.25
    m, n_sub = 24, 700 - 24 + 1
    cols = [MotifColumns(x[:, k] * 1.1 + 0.3, np.ones(n_sub, bool), m, (-120, 120))
            for k in range(6)]
    dims = [(x[:, k], None, cols[k], None, None) for k in range(6)]
    dims += [(x[:500, 0], None, cols[0], None, None),
             (x[:, 1].astype(np.float32), None, cols[1], None, None)]
    made = _units(dims)
    assert made[6] is None and made[7] is None
    for (a, _, c, _, _), unit in zip(dims[:6], made[:6], strict=True):
        alone, together = _Rows(a, c, 0, None, None), _Rows(a, c, 0, None, None, unit)
        for name in ("sub", "raw", "sum_sq", "unit", "series"):
            got, expected = getattr(together, name), getattr(alone, name)
            assert got.shape == expected.shape and got.dtype == expected.dtype
            assert np.ascontiguousarray(got).tobytes() == np.ascontiguousarray(expected).tobytes()
