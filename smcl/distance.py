"""Point-wise distances and the all-pairs subsequence-distance kernel.

The paper's *point-wise distance* between two equally long time series x and y is the list
``d(t) = [x(t) - y(t)]^2`` ("Learning Concepts", definitions); for a multidimensional series the
squares are summed over the dimensions. Every distance of the learner is the *mean* of a
point-wise distance: pattern matching slides a concept's center over a window (`sliding_distance`)
and constrained motif discovery needs, per dimension, the minimum, its location and the maximum of
the distances between every ŵ-long subsequence of one window and every one of another (Algorithm 2,
lines 6-9; `subsequence_extrema`). The latter is the hot spot of the whole learner: 2377 × 2377
distances per dimension per window pair at the paper's sizes.

Public functions validate and shape; the private ``_`` kernels do the arithmetic (the stumpy
``stump`` / ``_stump`` split).
"""

from __future__ import annotations

import ctypes
import glob
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import as_strided, sliding_window_view
from scipy import fft as _fft
from scipy.fft import next_fast_len
from scipy.signal import fftconvolve

from smcl.errors import InputError

__all__ = [
    "PairExtrema",
    "pointwise_distance",
    "mean_distance",
    "sliding_distance",
    "subsequence_extrema",
]

# Rows of the distance matrix computed at a time: a (256 x 2377) float32 block is 2.4 MB and
# stays in cache while it is reduced (never materialise the whole matrix).
_BLOCK_ROWS = 256


@dataclass(frozen=True)
class PairExtrema:
    """The extrema of all mean point-wise distances between the subsequences of two series.

    Attributes
    ----------
    d_min : float
        The smallest allowed distance (Algorithm 2's ``d_n``); ``inf`` when no pair is allowed.
    i, j : int
        Start of the minimising subsequence in the first and in the second series (the seed pair,
        Algorithm 2's ``mn``); ``-1`` when no pair is allowed.
    d_max : float
        The largest distance over all pairs (Algorithm 2's ``d_x``).
    """

    d_min: float
    i: int
    j: int
    d_max: float


def _as_series(x, name: str, *, ndim: int) -> np.ndarray:
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        raise InputError(f"{name} must be numeric, got dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if arr.ndim == ndim - 1 and ndim == 2:
        arr = arr[:, None]
    if arr.ndim != ndim:
        raise InputError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise InputError(f"{name} is empty")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} has non-finite values (NaN or inf)")
    return arr


def pointwise_distance(x, y) -> np.ndarray:
    """Return the point-wise distance of two equally long series.

    Parameters
    ----------
    x, y : array_like, shape (L,) or (L, D)
        Two time series of the same shape.

    Returns
    -------
    numpy.ndarray, shape (L,)
        ``d(t) = sum_k [x_k(t) - y_k(t)]^2``.

    Notes
    -----
    The paper's definition ("Point-wise Distance"), with the squares summed over the dimensions of
    a multidimensional series (its concept definition uses the vector difference).
    """
    x = _as_series(x, "x", ndim=2)
    y = _as_series(y, "y", ndim=2)
    if x.shape != y.shape:
        raise InputError(f"x and y must have the same shape, got {x.shape} and {y.shape}")
    return _pointwise(x, y)


def _pointwise(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    diff = x - y
    return np.einsum("td,td->t", diff, diff) if diff.ndim == 2 else diff * diff


def mean_distance(x, y) -> float:
    """Return the mean of the point-wise distance of two equally long series, ``D(x, y)``."""
    return float(pointwise_distance(x, y).mean())


def sliding_distance(window, center) -> np.ndarray:
    """Return the mean point-wise distance of `center` to every subsequence of `window`.

    Parameters
    ----------
    window : array_like, shape (T, D)
        The signal around a change point, restricted to the concept's dimensions.
    center : array_like, shape (L, D)
        A concept's center ``c``, ``L <= T``.

    Returns
    -------
    numpy.ndarray, shape (T - L + 1,)
        ``out[o] = mean_t sum_k [window(o + t, k) - center(t, k)]^2``.

    Notes
    -----
    Pattern matching ("Pattern Matching": "the point-wise distance d(sm_j, c_i) is calculated
    between every subsequence of sm of the length |c_i|") needs the best offset of every concept.
    The squares expand into sliding sums of ``window**2``, the constant ``sum(center**2)`` and a
    cross-correlation, computed by FFT: O(T log T) per dimension instead of O(T L).
    """
    window = _as_series(window, "window", ndim=2)
    center = _as_series(center, "center", ndim=2)
    if window.shape[1] != center.shape[1]:
        raise InputError(
            f"window and center must have the same number of dimensions, got {window.shape[1]} "
            f"and {center.shape[1]}"
        )
    if center.shape[0] > window.shape[0]:
        raise InputError(
            f"center ({center.shape[0]} samples) is longer than the window ({window.shape[0]})"
        )
    return _sliding_distance(window, center)


def _sliding_distance(window: np.ndarray, center: np.ndarray) -> np.ndarray:
    length = center.shape[0]
    # Shift both by the center's mean: the distance is unchanged and the expansion below
    # cancels less.
    shift = center.mean(axis=0)
    w = window - shift
    c = center - shift
    csum = np.concatenate([np.zeros((1, w.shape[1])), np.cumsum(w * w, axis=0)])
    win_sq = (csum[length:] - csum[:-length]).sum(axis=1)
    cross = fftconvolve(w, c[::-1], mode="valid", axes=0).sum(axis=1)
    out = (win_sq + float(np.sum(c * c)) - 2.0 * cross) / length
    return np.maximum(out, 0.0)


class _WindowSpectrum:
    """A window's spectra and sliding sums, computed once for every concept matched against it.

    `sliding` gives what `sliding_distance` gives, for any subset of the window's dimensions:
    the cross-correlation of each concept (and stretch) costs one FFT of the center and one
    inverse FFT, the window's own transforms being shared. Both are shifted by the window's mean
    (the distance is unchanged and the expansion cancels less).
    """

    def __init__(self, window: np.ndarray) -> None:
        self.length = window.shape[0]
        self.shift = window.mean(axis=0)
        w = window - self.shift
        self.n_fft = next_fast_len(2 * self.length, real=True)  # >= T + L - 1 for any L <= T
        self.spectrum = _fft.rfft(w, n=self.n_fft, axis=0)
        self.csum = np.concatenate([np.zeros((1, w.shape[1])), np.cumsum(w * w, axis=0)])

    def sliding(self, dims: list[int], center: np.ndarray) -> np.ndarray:
        """Mean point-wise distance of `center` (L, len(dims)) to every subsequence."""
        return self.sliding_many(dims, [center])[0]

    def sliding_many(self, dims: list[int], centers: list[np.ndarray]) -> list[np.ndarray]:
        """`sliding` of several centers over the same dimensions (a concept's stretches).

        One forward FFT of all the centers and one inverse FFT of all the products: the same
        numbers as one `sliding` per center (scipy's FFT transforms each column alike), with two
        transform calls instead of two per center.
        """
        shift = self.shift[dims]
        shifted = [center - shift for center in centers]
        stack = np.zeros((max(c.shape[0] for c in shifted), len(shifted), len(dims)))
        for k, c in enumerate(shifted):
            stack[: c.shape[0], k] = c[::-1]
        c_spec = _fft.rfft(stack, n=self.n_fft, axis=0)
        product = (self.spectrum[:, dims][:, None, :] * c_spec).sum(axis=2)
        full = _fft.irfft(product, n=self.n_fft, axis=0)
        csum = self.csum[:, dims]
        out = []
        for k, c in enumerate(shifted):
            length = c.shape[0]
            cross = full[length - 1 : self.length, k]
            win_sq = (csum[length:] - csum[:-length]).sum(axis=1)
            out.append(np.maximum((win_sq + float(np.sum(c * c)) - 2.0 * cross) / length, 0.0))
        return out


def subsequence_extrema(
    a,
    b,
    m: int,
    *,
    exclude: tuple[int, int] | None = None,
    allowed_a=None,
    allowed_b=None,
) -> PairExtrema:
    """Return the extrema of the distances between all m-long subsequences of `a` and of `b`.

    Parameters
    ----------
    a, b : array_like, shape (n_a,) and (n_b,)
        One dimension of two windows (``w_new`` and a window of the working memory).
    m : int
        Subsequence length ŵ, ``1 <= m <= min(n_a, n_b)``.
    exclude : (lo, hi), optional
        Pairs with ``lo < j - i < hi`` take no part in the minimum: the band of trivial matches
        when the two windows overlap in the stream.
    allowed_a, allowed_b : array_like of bool, optional
        Which subsequences (by start) of `a` and `b` may form the minimising pair; the others take
        part in the maximum only. Motif discovery disallows flat (trivial) subsequences.

    Returns
    -------
    PairExtrema
        ``d_min``, its location ``(i, j)`` and ``d_max`` of
        ``d(i, j) = mean_t [a(i + t) - b(j + t)]^2``, ``t = 0 .. m - 1``.

    Notes
    -----
    Algorithm 2, lines 6-9: ``mx``/``d_x`` and ``mn``/``d_n`` of ``d(sub(w_new, ŵ), sub(w, ŵ))``.
    Ties go to the smallest ``i``, then the smallest ``j`` (row-major order).
    """
    a = _as_series(a, "a", ndim=1)
    b = _as_series(b, "b", ndim=1)
    if not isinstance(m, (int, np.integer)) or isinstance(m, bool) or m < 1:
        raise InputError(f"subsequence length m must be a positive integer, got {m!r}")
    m = int(m)
    if m > min(a.shape[0], b.shape[0]):
        raise InputError(
            f"subsequence length m = {m} exceeds a series length ({a.shape[0]}, {b.shape[0]})"
        )
    na, nb = a.shape[0] - m + 1, b.shape[0] - m + 1
    ok_a = _mask(allowed_a, na, "allowed_a")
    ok_b = _mask(allowed_b, nb, "allowed_b")
    if exclude is not None:
        lo, hi = (int(v) for v in exclude)
        exclude = (lo, hi) if hi - lo > 1 else None
    return _subsequence_extrema(a, b, m, exclude, ok_a, ok_b)


def _mask(mask, n: int, name: str) -> np.ndarray | None:
    if mask is None:
        return None
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != (n,):
        raise InputError(f"{name} must have one flag per subsequence ({n}), got {mask.shape}")
    return None if mask.all() else mask


def _subsequence_extrema(
    a: np.ndarray,
    b: np.ndarray,
    m: int,
    exclude: tuple[int, int] | None,
    ok_a: np.ndarray | None,
    ok_b: np.ndarray | None,
) -> PairExtrema:
    d_rows, best_j, d_max = _row_minima(a, b, m, exclude, ok_a, ok_b)
    i = int(np.argmin(d_rows))
    if not np.isfinite(d_rows[i]):
        return PairExtrema(np.inf, -1, -1, d_max)
    return PairExtrema(float(d_rows[i]), i, int(best_j[i]), d_max)


def _row_minima(
    a: np.ndarray,
    b: np.ndarray,
    m: int,
    exclude: tuple[int, int] | None,
    ok_a: np.ndarray | None,
    ok_b: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """All-pairs kernel: for every subsequence of `a`, its nearest allowed one in `b`.

    Returns ``d_rows`` (inf for a row with no allowed pair), ``best_j`` and ``d_max``.

    ``d(i, j) = (S_a(i) + S_b(j) - 2 QT(i, j)) / m`` with the sliding sums of squares S and the
    dot products QT. One matrix product per block of rows gives ``G = QT - S_b / 2`` (S_b rides
    in an extra column), so that ``argmin_j d = argmax_j G`` and ``argmax_j d = argmin_j G``: two
    reductions per block, never the whole matrix. The products run in float32 (twice the speed
    of float64) on series shifted by their common mean and scaled to at most 1; the per-row winners
    are then re-scored exactly in float64, so the returned distances are exact for the pairs
    returned, and a pair can only lose to another in its own row by float32 rounding (relative
    1e-6 of the sums). Which of two such pairs wins depends on how the BLAS rounds the product,
    and OpenBLAS rounds a product split over threads differently: the products run on one
    thread (`one_blas_thread`), so the winner is the same whatever ``OPENBLAS_NUM_THREADS``
    says.
    """
    shift = 0.5 * (a.mean() + b.mean())
    a64 = a - shift
    b64 = b - shift
    scale = max(float(np.abs(a64).max()), float(np.abs(b64).max()))
    if scale == 0.0:  # both constant and equal: every distance is zero
        scale = 1.0
    a64 /= scale
    b64 /= scale
    sub_a = sliding_window_view(a64, m)
    sub_b = sliding_window_view(b64, m)
    na, nb = sub_a.shape[0], sub_b.shape[0]
    sq_b = _sliding_sum(b64 * b64, m)
    left = np.empty((na, m + 1), dtype=np.float32)
    left[:, :m] = sub_a
    left[:, m] = 1.0
    right = np.empty((nb, m + 1), dtype=np.float32)
    right[:, :m] = sub_b
    right[:, m] = -0.5 * sq_b
    right_t = right.T.copy()
    best_j = np.empty(na, dtype=np.intp)
    worst_j = np.empty(na, dtype=np.intp)
    block = np.empty((min(_BLOCK_ROWS, na), nb), dtype=np.float32)
    cols_off = None if ok_b is None else np.flatnonzero(~ok_b)
    with one_blas_thread():
        for r0 in range(0, na, _BLOCK_ROWS):
            r1 = min(r0 + _BLOCK_ROWS, na)
            g = block[: r1 - r0]
            np.matmul(left[r0:r1], right_t, out=g)
            worst_j[r0:r1] = g.argmin(axis=1)
            if cols_off is not None and cols_off.size:
                g[:, cols_off] = -np.inf
            if exclude is not None:
                _fill_band(g, r0, exclude, -np.inf)
            best_j[r0:r1] = g.argmax(axis=1)
    rows = np.arange(na)
    sq = scale * scale
    d_rows = _exact(sub_a, sub_b, rows, best_j, m) * sq
    d_max = float(_exact(sub_a, sub_b, rows, worst_j, m).max()) * sq
    # A row whose every pair is disallowed returns a disallowed argmax: mask it afterwards.
    valid = np.ones(na, dtype=bool) if ok_a is None else ok_a.copy()
    if ok_b is not None:
        valid &= ok_b[best_j]
    if exclude is not None:
        lag = best_j - rows
        valid &= (lag <= exclude[0]) | (lag >= exclude[1])
    d_rows[~valid] = np.inf
    return d_rows, best_j, d_max


def _sparse_row_minima(
    a: np.ndarray,
    b: np.ndarray,
    m: int,
    exclude: tuple[int, int] | None,
    ok_a: np.ndarray,
    ok_b: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, float]:
    """`_row_minima` for motif discovery, where most subsequences are flat and may not seed.

    Same outputs. The per-row minima over the allowed pairs are computed as in `_row_minima`
    (exact for the pair returned), but only the allowed rows x allowed columns block of the matrix
    is formed. Pairs with a flat side enter ``d_max`` through the bound
    ``d(i, j) <= (mu_i - mu_j)^2 + (s_i + s_j)^2`` (means and standard deviations of the two
    subsequences; ``d = (mu_i - mu_j)^2 + s_i^2 + s_j^2 - 2 cov``), taken at the extreme means:
    ``d_max`` is then at least the exact maximum and exceeds it by at most ``4 s_i s_j`` of the
    maximising pair, small because a flat subsequence's s is at most ``flat_tol`` of its
    window's. A silent sensor or a cruising motor is flat almost everywhere, so this costs a
    small fraction of the dense kernel. The blocks of rows and their products are those of
    `_row_minima`'s arithmetic on the allowed block (the same float32 numbers, so the same
    winners); the band of trivial matches is one run of columns per row (`_fill_band_at`).
    """
    na = a.shape[0] - m + 1
    rows_a = np.flatnonzero(ok_a)
    cols_b = np.flatnonzero(ok_b)
    d_rows = np.full(na, np.inf)
    best_j = np.zeros(na, dtype=np.intp)
    shift = 0.5 * (a.mean() + b.mean())
    scale = max(float(np.abs(a - shift).max()), float(np.abs(b - shift).max())) or 1.0
    a64 = (a - shift) / scale
    b64 = (b - shift) / scale
    sub_a = sliding_window_view(a64, m)
    sub_b = sliding_window_view(b64, m)
    mu_a, s_a = _sliding_moments(a64, m)
    mu_b, s_b = _sliding_moments(b64, m)
    d_max = 0.0
    if rows_a.size and cols_b.size:
        right_t = _augmented(sub_b[cols_b], _sliding_sum(b64 * b64, m)[cols_b], right=True)
        right_t = right_t.T.copy()
        left = _augmented(sub_a[rows_a], None, right=False)
        block = np.empty((min(_BLOCK_ROWS, rows_a.size), cols_b.size), dtype=np.float32)
        with one_blas_thread():
            for r0 in range(0, rows_a.size, _BLOCK_ROWS):
                rows = rows_a[r0 : r0 + _BLOCK_ROWS]
                g = block[: rows.size]
                np.matmul(left[r0 : r0 + _BLOCK_ROWS], right_t, out=g)
                worst = cols_b[g.argmin(axis=1)]
                d_max = max(d_max, float(_exact(sub_a, sub_b, rows, worst, m).max()))
                if exclude is not None:
                    _fill_band_at(g, rows, cols_b, exclude, -np.inf)
                best = cols_b[g.argmax(axis=1)]
                best_j[rows] = best
                d_rows[rows] = _exact(sub_a, sub_b, rows, best, m)
        if exclude is not None:
            lag = best_j[rows_a] - rows_a
            banned = rows_a[(lag > exclude[0]) & (lag < exclude[1])]
            d_rows[banned] = np.inf
    flat_a = ~ok_a
    flat_b = ~ok_b
    d_max = max(
        d_max,
        _bound(mu_a[ok_a], s_a[ok_a], mu_b[flat_b], s_b[flat_b]),
        _bound(mu_b[ok_b], s_b[ok_b], mu_a[flat_a], s_a[flat_a]),
        _bound(mu_a[flat_a], s_a[flat_a], mu_b[flat_b], s_b[flat_b]),
    )
    sq = scale * scale
    return d_rows * sq, best_j, d_max * sq


def _sliding_moments(x: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    mean = _sliding_sum(x, m) / m
    var = _sliding_sum(x * x, m) / m - mean * mean
    return mean, np.sqrt(np.maximum(var, 0.0))


def _bound(mu_x, s_x, mu_y, s_y) -> float:
    """Max over pairs of ``(mu_x - mu_y)^2 + (s_x + s_y)^2``, bounded at the extremes of mu_y."""
    if mu_x.size == 0 or mu_y.size == 0:
        return 0.0
    spread = np.maximum(np.abs(mu_x - mu_y.min()), np.abs(mu_y.max() - mu_x))
    return float(np.max(spread**2 + (s_x + s_y.max()) ** 2))


def _augmented(sub: np.ndarray, sq: np.ndarray | None, *, right: bool) -> np.ndarray:
    """``[sub, 1]`` (left) or ``[sub, -sq / 2]`` (right), in float32 (see `_row_minima`)."""
    out = np.empty((sub.shape[0], sub.shape[1] + 1), dtype=np.float32)
    out[:, :-1] = sub
    out[:, -1] = -0.5 * sq if right else 1.0
    return out


def _sliding_sum(x: np.ndarray, m: int) -> np.ndarray:
    csum = np.concatenate([[0.0], np.cumsum(x)])
    return csum[m:] - csum[:-m]


def _exact(sub_a: np.ndarray, sub_b: np.ndarray, rows: np.ndarray, cols: np.ndarray, m: int):
    diff = sub_a[rows] - sub_b[cols]
    return np.einsum("ij,ij->i", diff, diff) / m


def _fill_band_at(g: np.ndarray, rows: np.ndarray, cols: np.ndarray, exclude: tuple[int, int],
                  value: float) -> None:
    """Set ``g[k, c] = value`` where ``lo < cols[c] - rows[k] < hi`` (the trivial-match band).

    `g` has one row per entry of `rows` and one column per entry of `cols` (increasing, as the
    allowed subsequences of the sparse kernel): each row's band is one run of columns, found by
    bisection and written through flat indices, instead of comparing every lag with the band.
    """
    lo, hi = exclude
    start = np.searchsorted(cols, rows + lo, side="right")
    stop = np.searchsorted(cols, rows + hi, side="left")
    length = np.maximum(stop - start, 0)
    total = int(length.sum())
    if total:
        first = np.arange(rows.size) * g.shape[1] + start
        offset = np.cumsum(length) - length
        np.put(g, np.repeat(first - offset, length) + np.arange(total), value)


def _fill_band(g: np.ndarray, r0: int, exclude: tuple[int, int], value: float) -> None:
    """Set ``g[r, j] = value`` where ``lo < j - (r0 + r) < hi`` (the trivial-match band)."""
    lo, hi = exclude
    n_rows, n_cols = g.shape
    first = lo + 1  # band columns of global row i: [i + first, i + hi)
    width = hi - first
    # Rows whose band lies wholly inside the block's columns form a strided diagonal stripe.
    r_in0 = max(0, -(r0 + first))
    r_in1 = min(n_rows, n_cols - (r0 + hi) + 1)
    if r_in1 > r_in0 and width > 0:
        flat = g.reshape(-1)
        start = r_in0 * n_cols + (r0 + r_in0 + first)
        stripe = as_strided(
            flat[start:],
            shape=(r_in1 - r_in0, width),
            strides=((n_cols + 1) * g.itemsize, g.itemsize),
            writeable=True,
        )
        stripe[...] = value
        edge_rows = [*range(0, min(r_in0, n_rows)), *range(max(r_in1, r_in0), n_rows)]
    else:
        edge_rows = range(n_rows)
    for r in edge_rows:
        c0 = max(0, r0 + r + first)
        c1 = min(n_cols, r0 + r + hi)
        if c1 > c0:
            g[r, c0:c1] = value


# numpy's OpenBLAS, reached through ctypes (threadpoolctl does the same; no dependency): its
# get/set thread-count functions, found once, None where numpy uses another BLAS.
_BLAS_LOCK = threading.Lock()
_blas: dict = {"found": False, "controls": None, "depth": 0, "saved": 1}


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run numpy's OpenBLAS on one thread inside the block (restored after; nests, thread-safe).

    The all-pairs kernel's products are small (at most 256 x 2377 x 25 multiply-adds): OpenBLAS
    splits them over its threads, whose spinning while they wait cost more CPU than the split
    saved (measured on a 10-minute session stream, 2 cores: the CMD kernel's 260 calls took
    5.3 s of CPU with two threads against 2.4 s with one, and more wall time). The split also
    rounds the float32 products differently: on that stream the thread count changed some row's
    winning pair in 82 of the 260 calls (near-equal pairs are common), and one event of the
    learner. A no-op where numpy's BLAS is not OpenBLAS (then as before).
    """
    with _BLAS_LOCK:
        if not _blas["found"]:
            _blas["controls"], _blas["found"] = _openblas_controls(), True
        controls = _blas["controls"]
        if controls is not None and _blas["depth"] == 0:
            _blas["saved"] = controls[0]()
            controls[1](1)
        _blas["depth"] += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _blas["depth"] -= 1
            if controls is not None and _blas["depth"] == 0:
                controls[1](_blas["saved"])


def _openblas_controls():
    """Return ``(get_num_threads, set_num_threads)`` of numpy's OpenBLAS, or None."""
    root = os.path.dirname(np.__file__)
    # the library bundled in numpy's wheel (numpy.libs beside it, .dylibs inside it), then any
    # OpenBLAS loaded in the process (a system numpy)
    paths = [*sorted(glob.glob(os.path.join(os.path.dirname(root), "numpy.libs", "*openblas*"))),
             *sorted(glob.glob(os.path.join(root, ".dylibs", "*openblas*")))]
    try:
        with open("/proc/self/maps") as maps:
            loaded = {line.split()[-1] for line in maps if "/" in line}
        paths += sorted(p for p in loaded if "openblas" in os.path.basename(p))
    except OSError:
        pass
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in ("scipy_openblas", "openblas"):
            for suffix in ("64_", ""):
                get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                put = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    get.argtypes, get.restype = [], ctypes.c_int
                    put.argtypes, put.restype = [ctypes.c_int], None
                    return get, put
    return None
