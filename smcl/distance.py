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
import math
import os
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import as_strided, sliding_window_view
from scipy import fft as _fft
from scipy.fft import next_fast_len
from scipy.signal import fftconvolve

from smcl.errors import InputError

__all__ = [
    "MotifColumns",
    "PairExtrema",
    "RowTable",
    "motif_extrema",
    "motif_extrema_many",
    "pointwise_distance",
    "mean_distance",
    "sliding_distance",
    "subsequence_extrema",
]

# Rows of the distance matrix computed at a time: a (256 x 2377) float32 block is 2.4 MB and
# stays in cache while it is reduced (never materialise the whole matrix).
_BLOCK_ROWS = 256
# Rows of close means computed together against the run of columns their means allow: 16
# since the tiles of all dimensions are reduced together (`_scan_tiles`; 32 before, when
# each dimension's tiles were a call of their own and more, narrower tiles did not pay).
_TILE_ROWS = 16
# The float32 scan lays its tiles in arrays by the width of their runs: up to 48, 192, 768
# columns, and wider (`_scan_tiles`).
_WIDTH_CLASSES = np.array([48, 192, 768])
_U32 = float(np.finfo(np.float32).eps) / 2  # unit roundoffs
_U64 = float(np.finfo(np.float64).eps) / 2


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

    def sliding_many(self, dims: list[int], centers: list[np.ndarray],
                     spans: list[tuple[int, int]] | None = None) -> list[np.ndarray]:
        """`sliding` of several centers over the same dimensions (a concept's stretches).

        One forward FFT of all the centers and one inverse FFT of all the products: the same
        numbers as one `sliding` per center (scipy's FFT transforms each column alike), with two
        transform calls instead of two per center. With `spans`, center k's distances are
        computed for the offsets ``spans[k][0] .. spans[k][1] - 1`` only (the same numbers as
        those entries of the whole profile).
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
            lo, hi = (0, self.length - length + 1) if spans is None else spans[k]
            cross = full[length - 1 + lo : length - 1 + hi, k]
            win_sq = (csum[length + lo : length + hi] - csum[lo:hi]).sum(axis=1)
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

    Every allowed row's exact minimum over the allowed columns outside the band (inf when none
    is), its column, and ``d_max``: `motif_extrema` with every row wanted.
    """
    columns = MotifColumns(b, ok_b, m, exclude, want_max=True)
    d_rows, best_j, _, d_max = motif_extrema(a, ok_a, columns)
    return d_rows, best_j, d_max


class MotifColumns:
    """One dimension of a window of W as the columns of motif discovery's kernel.

    Everything the kernel needs of `b` is computed once and kept while the window sits in W,
    together with what the kernel learned of it against rows of later windows (`RowTable`, by
    stream position: the windows of successive change points overlap, so a window of W meets
    the same stretches of the stream again and again).

    Parameters
    ----------
    b : numpy.ndarray
        The dimension in the window.
    ok_b : numpy.ndarray of bool
        Its non-flat subsequences: only they form pairs.
    m : int
        ŵ.
    band : (lo, hi) or None
        Pairs whose stream positions differ by ``lo < q - p < hi`` are trivial matches and take
        no part in the minima.
    want_max : bool
        Whether ``d_max`` is wanted.
    mean, std : numpy.ndarray, optional
        Mean and standard deviation of every m-long subsequence (a `Window` has them).
    start : int
        Stream position of ``b[0]``.
    """

    def __init__(self, b: np.ndarray, ok_b: np.ndarray, m: int, band, *, want_max: bool = False,
                 mean: np.ndarray | None = None, std: np.ndarray | None = None,
                 start: int = 0) -> None:
        self.m, self.band, self.want_max, self.start = m, band, want_max, int(start)
        self.series = b
        self.ok = np.asarray(ok_b, dtype=bool)
        self.cols = np.flatnonzero(self.ok)
        # products run on b shifted by its mean and scaled to at most 1 (their sums cancel less)
        self.shift = float(b.mean())
        self.scale = float(np.abs(b - self.shift).max()) or 1.0
        self.sq = self.scale * self.scale
        b_unit = (b - self.shift) / self.scale
        self.sub, self.raw = _windows(b_unit, m), _windows(b, m)
        self.sum_sq = _sliding_sum(b_unit * b_unit, m)
        self.mean, self.std, self.moment_err = _moments(b, m, mean, std)
        self.norm = np.sqrt(self.sum_sq[self.cols])
        self.half = 0.5 * self.sum_sq[self.cols]
        self.norm_max = float(self.norm.max()) if self.cols.size else 0.0
        self.half_max = float(self.half.max()) if self.cols.size else 0.0
        self.pos_by_mean = np.argsort(self.mean[self.cols], kind="stable")
        self.by_mean = self.cols[self.pos_by_mean]
        self.mean_sorted = self.mean[self.by_mean]
        self.std_sorted = np.sort(self.std[self.cols])
        self.table = RowTable()
        self._right: dict = {}

    def right(self, dtype) -> np.ndarray:
        """``[sub, -S_b / 2]`` of the allowed columns, transposed, in `dtype`."""
        if dtype not in self._right:
            self._right[dtype] = _augmented(self.sub[self.cols], self.sum_sq[self.cols],
                                            right=True, dtype=dtype).T.copy()
        return self._right[dtype]

    def right_by_mean(self, dtype) -> np.ndarray:
        """`right` with the columns in the order of their means (`by_mean`)."""
        key = ("by_mean", dtype)
        if key not in self._right:  # made from the columns in that order: the same entries
            self._right[key] = _augmented(self.sub[self.by_mean], self.sum_sq[self.by_mean],
                                          right=True, dtype=dtype).T.copy()
        return self._right[key]


def motif_extrema(
    a: np.ndarray,
    ok_a: np.ndarray,
    columns: MotifColumns,
    *,
    start: int = 0,
    wanted: np.ndarray | None = None,
    all_wanted: bool = True,
    mean: np.ndarray | None = None,
    std: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Algorithm 2, lines 6-9, for one dimension of ``w_new`` (`a`) and of a window of W.

    Parameters
    ----------
    a : numpy.ndarray
        The dimension in ``w_new``.
    ok_a : numpy.ndarray of bool
        Its non-flat subsequences: only they form pairs.
    columns : MotifColumns
        The dimension in the window of W.
    start : int
        Stream position of ``a[0]``.
    wanted : numpy.ndarray of bool, optional
        The rows of `a` whose own minima are wanted (the seeds' span); all when None.
    all_wanted : bool
        Whether every wanted row's minimum is wanted (several seeds are tried), or only the
        smallest of them (one seed is).
    mean, std : numpy.ndarray, optional
        Mean and standard deviation of every m-long subsequence of `a`.

    Returns
    -------
    d_rows : numpy.ndarray
        The exact minimum of every wanted allowed row (inf when the band bans all its pairs);
        without `all_wanted`, of the wanted rows holding the smallest of them only. Other
        entries are inf.
    best_j : numpy.ndarray of int
        The column of each of these minima (exact ties: the smallest column).
    d_min : float
        ``d_n``: the smallest distance of all allowed pairs outside the band (inf if none).
    d_max : float
        The largest distance of all allowed pairs, exact, or the bound of a pair with a flat
        side when larger (see Notes); NaN unless ``columns.want_max``.

    Notes
    -----
    ``d(i, j) = (S_a(i) + S_b(j) - 2 QT(i, j)) / m`` with the sliding sums of squares S and the
    dot products QT; a matrix product per block of rows gives ``G = QT - S_b / 2`` (S_b rides in
    an extra column), so that ``argmin_j d = argmax_j G``: one reduction per side, never the
    whole matrix. The products run in float32 on the series shifted and scaled to `b`'s unit,
    on one BLAS thread (`one_blas_thread`).

    Every result is exact, whatever the BLAS rounds. Float32 gives each row an interval for its
    minimum (and maximum): ``G`` errs by at most ``(m + 4) u (|a_i| |b_j| + S_b(j) / 2)``
    (Euclidean norms, u the unit roundoff: the inputs' rounding and an (m + 1)-term dot
    product). A row whose interval can hold an answer is resolved: its products are recomputed
    in float64, and its pairs within float64's bound of the row's extreme are re-scored exactly
    on the raw series (ties: the smallest column). A quarter of the
    rows of a session's stream hold such near-equal pairs (near-identical stretches): without
    this, which one won depended on the BLAS, its thread count and the product's shape.

    Most rows are not computed at all. Without ``d_max`` only the wanted rows and ``d_n``, a
    single number, are needed: a row whose subsequence's mean and standard deviation are
    further from every column's than the smallest distance known (``d >= (mu_i - mu_j)^2 +
    (s_i - s_j)^2``, widened by the moments' rounding) cannot hold it and is skipped; at 0
    nothing comes below. A row that is computed meets only the run of columns whose means are
    close enough to its own (``d >= (mu_i - mu_j)^2`` again; `_scan_below`). What
    was computed stays in ``columns.table``.

    Pairs with a flat side enter ``d_max`` through the bound ``d(i, j) <= (mu_i - mu_j)^2 +
    (s_i + s_j)^2``, taken at the extreme means: at least their exact maximum, at most
    ``4 s_i s_j`` above it, small because a flat subsequence's s is at most ``flat_tol`` of its
    window's.
    """
    return motif_extrema_many([(a, ok_a, columns, mean, std)], start=start, wanted=wanted,
                              all_wanted=all_wanted)[0]


def motif_extrema_many(
    dims: Sequence[tuple[np.ndarray, np.ndarray, MotifColumns, np.ndarray | None,
                         np.ndarray | None]],
    *,
    start: int = 0,
    wanted: np.ndarray | None = None,
    all_wanted: bool = True,
) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """`motif_extrema` of several dimensions of the same two windows, at once.

    `dims` holds one ``(a, ok_a, columns, mean, std)`` per dimension; the result is the list of
    their `motif_extrema`, the same numbers. The dimensions' first guesses (`_guess`), the
    moments' test of their rows (`_could_hold`) and their float32 scans (`_scan_below`, the
    bulk of a call) run as one set of numpy calls for all of them, not one per dimension; each
    dimension's preparation and settling (`_Extrema`) stay its own.
    """
    prepared = _units(dims)
    calls = [_Extrema(a, ok_a, c, start, wanted, all_wanted, mean, std, unit)
             for (a, ok_a, c, mean, std), unit in zip(dims, prepared, strict=True)]
    for group in _by_band([x for x in calls if x.guessing]):
        found = _guess([x.kernel for x in group], [x.rows for x in group],
                       [x.is_wanted for x in group])
        for x, (low, low_want) in zip(group, found, strict=True):
            x.low, x.low_want = min(x.low, low), min(x.low_want, low_want)
    for x in calls:
        x.plan()
    # nothing is below 0: at 0 no row needs its moments' test
    testing = [x for x in calls if x.rest is not None and x.rest.size and x.low > 0.0]
    if testing:
        nears = _could_hold([x.kernel for x in testing], [x.rest for x in testing],
                            [x.low for x in testing])
        for x, near in zip(testing, nears, strict=True):
            x.near = near
    for x in calls:
        if x.rest is not None:
            x.todo = np.concatenate([x.fresh, x.near])
    for group in _by_band([x for x in calls if x.todo is not None]):
        lows = _scan_below([(x.kernel, x.todo, x.is_wanted[x.todo], x.low_want, x.low)
                            for x in group])
        for x, low in zip(group, lows, strict=True):
            x.low = low
    return [x.finish() for x in calls]


def _units(dims) -> list:
    """Each dimension's rows in its columns' unit, computed for all dimensions at once.

    Per dimension ``(unit, sum_sq, sub, raw_sub)``: ``(a - shift) / scale`` in the columns'
    unit, its sliding sums of squares, and the subsequences of it and of `a` (from a copy)
    (the same numbers as `_Rows` computes alone: the
    same element-wise steps, and cumsum adds along a row one term after another either way), as
    rows of (dims, n) arrays. None for a dimension whose series' length or ŵ differs from the
    first's, or not float64 (it is computed alone).
    """
    if not dims:
        return []
    n, m = dims[0][0].shape[0], dims[0][2].m
    same = [isinstance(a, np.ndarray) and a.dtype == np.float64 and a.ndim == 1
            and a.shape[0] == n and c.m == m for a, _, c, _, _ in dims]
    at = [k for k, ok in enumerate(same) if ok]
    out: list = [None] * len(dims)
    if len(at) < 2:
        return out
    raw = np.array([dims[k][0] for k in at])
    shift = np.array([dims[k][2].shift for k in at])
    scale = np.array([dims[k][2].scale for k in at])
    unit = (raw - shift[:, None]) / scale[:, None]
    csum = np.empty((len(at), n + 1))
    csum[:, 0] = 0.0
    np.cumsum(unit * unit, axis=1, out=csum[:, 1:])
    sum_sq = csum[:, m:] - csum[:, :-m]
    step = n * unit.itemsize
    for row, k in enumerate(at):
        out[k] = (unit[row], sum_sq[row], _row_windows(unit, row * step, m),
                  _row_windows(raw, row * step, m))
    return out


def _row_windows(base: np.ndarray, offset: int, m: int) -> np.ndarray:
    """`_windows` of the row of the C-ordered 2-D `base` (owning its data) at byte `offset`."""
    out = np.ndarray((base.shape[1] - m + 1, m), base.dtype, base, offset, (base.itemsize,) * 2)
    out.flags.writeable = False
    return out


def _by_band(calls: list[_Extrema]) -> list[list[_Extrema]]:
    """Group the calls by band and ŵ (one group for the dimensions of a window pair)."""
    groups: dict = {}
    for x in calls:
        groups.setdefault((x.kernel.band, x.c.m), []).append(x)
    return list(groups.values())


class _Extrema:
    """One dimension's `motif_extrema`: what comes before its float32 scan, and after.

    `plan` gives the rows to scan below the bounds `low` (every row) and `low_want` (the
    wanted rows): the wanted ones (`fresh`) and those of the others (`rest`) whose moments allow
    a distance of `low` or less (`near`, from `_could_hold`); `todo`, None when no scan is
    wanted, holds both. The scan sets `low`, then `finish` settles the rows that count and
    returns `motif_extrema`'s result.
    """

    def __init__(self, a, ok_a, c: MotifColumns, start, wanted, all_wanted, mean, std,
                 unit=None) -> None:
        self.c, self.all_wanted, self.todo, self.guessing = c, all_wanted, None, False
        self.rest, self.planning = None, False
        self.ok_a = ok_a = np.asarray(ok_a, dtype=bool)
        self.side = side = _Rows(a, c, start, mean, std, unit)
        na = side.sub.shape[0]
        self.rows = rows = np.flatnonzero(ok_a)
        self.known = known = c.table.rebase(side.start, na)
        self.want = want = rows if wanted is None else rows[wanted[rows]]
        self.low = np.inf
        if not (rows.size and c.cols.size):
            return
        self.kernel = kernel = _MotifKernel(side, c, known)
        self.is_wanted = is_wanted = np.zeros(na, dtype=bool)
        is_wanted[want] = True
        if c.want_max:  # every row
            kernel.scan(rows[~known.known[rows]])
            return
        # the wanted rows, and those that can come below the smallest distance known
        low = kernel.smallest(rows)[0]
        have_want = want[known.known[want]]
        low_want = float(known.lo_up[have_want].min()) if have_want.size else np.inf
        # a first guess (`_guess`) when most rows are not known yet
        self.guessing = np.count_nonzero(known.known[rows]) < rows.size // 2
        self.low, self.low_want, self.planning = low, low_want, True

    def plan(self) -> None:
        """Choose the rows to scan, once the guess has lowered `low` and `low_want`."""
        if not self.planning:  # nothing to scan
            return
        kernel, known, want, rows, is_wanted = (self.kernel, self.known, self.want, self.rows,
                                                self.is_wanted)
        low, low_want = self.low, self.low_want
        # rows not computed, or whose run of columns fell short of what they are needed for
        if self.all_wanted:  # every wanted row's own minimum, over all columns
            kernel.scan(want[~known.known[want] | (known.lo_out[want] < np.inf)])
            low = min(low, kernel.smallest(rows)[0])
            fresh = want[:0]
        else:
            low = min(low, low_want)
            fresh = want[~known.known[want]
                         | (~known.lo_exact[want] & (known.lo_out[want] <= low_want))]
        self.rest = rows[(~known.known[rows]
                          | (~known.lo_exact[rows] & (known.lo_out[rows] <= low)))
                         & ~is_wanted[rows]]
        self.fresh, self.near, self.low = fresh, self.rest[:0], low

    def finish(self) -> tuple[np.ndarray, np.ndarray, float, float]:
        """Settle the rows that count (`_MotifKernel.settle`); return `motif_extrema`'s result."""
        c, side, known, want, low = self.c, self.side, self.known, self.want, self.low
        high = -np.inf
        if self.rows.size and c.cols.size:
            low = min(low, self.kernel.settle(want, self.rows, self.all_wanted)[0])
            if c.want_max:
                high = self.kernel.settle_largest(self.rows)
        na = side.sub.shape[0]
        d_rows = np.full(na, np.inf)
        best_j = np.zeros(na, dtype=np.intp)
        if not self.all_wanted and want.size:  # the wanted rows at the smallest wanted minimum
            want = want[known.lo_exact[want] & (known.lo_up[want] == known.lo_up[want].min())]
        d_rows[want] = known.lo_up[want]
        best_j[want] = known.lo_j[want]
        if not c.want_max:
            return d_rows, best_j, low, float("nan")
        ok_a = self.ok_a
        flat_a, flat_b = ~ok_a, ~c.ok
        bounds = max(
            _bound(side.mean[ok_a], side.std[ok_a], c.mean[flat_b], c.std[flat_b]),
            _bound(c.mean[c.ok], c.std[c.ok], side.mean[flat_a], side.std[flat_a]),
            _bound(side.mean[flat_a], side.std[flat_a], c.mean[flat_b], c.std[flat_b]),
        )
        return d_rows, best_j, low, max(high, bounds)


def _windows(x: np.ndarray, m: int) -> np.ndarray:
    """Return the m-long subsequences of a 1-D series, a read-only view (sliding_window_view's).

    Built with the ndarray constructor on `x`'s base buffer: as_strided costs ten times as much
    (10 us a call, and the kernel makes two per call).
    """
    base = x if x.base is None else x.base
    if not (isinstance(base, np.ndarray) and base.flags.c_contiguous and base.dtype == x.dtype
            and x.strides[0] > 0):
        return as_strided(x, shape=(x.shape[0] - m + 1, m), strides=(x.strides[0],) * 2,
                          writeable=False)
    offset = 0 if base is x else (x.__array_interface__["data"][0]
                                  - base.__array_interface__["data"][0])
    out = np.ndarray((x.shape[0] - m + 1, m), x.dtype, base, offset, (x.strides[0],) * 2)
    out.flags.writeable = False
    return out


def _moments(x: np.ndarray, m: int, mean=None, std=None):
    """Means and standard deviations of the m-long subsequences, and a bound on their error."""
    if mean is None or std is None:
        sub = sliding_window_view(x, m)
        mean, std = sub.mean(axis=1), sub.std(axis=1)
    # numpy's two-pass moments of m values: a relative error of a few m u (generously)
    err = 1e-12 * (1.0 + float(np.abs(x).max()))
    return mean, std, err


class _Rows:
    """One dimension of ``w_new`` in a `MotifColumns`' unit: the kernel's rows."""

    def __init__(self, a: np.ndarray, c: MotifColumns, start: int, mean, std,
                 unit=None) -> None:
        self.start = int(start)
        if unit is None:
            a_unit = (a - c.shift) / c.scale
            self.sum_sq = _sliding_sum(a_unit * a_unit, c.m)
            self.sub, self.raw = _windows(a_unit, c.m), _windows(a, c.m)
        else:  # made with the other dimensions' (`_units`); `a` itself stays the series (its
            # layout steers numpy's sums in `_moments`)
            a_unit, self.sum_sq, self.sub, self.raw = unit
        self.series, self.unit = a, a_unit
        self._m, self._mean, self._std = c.m, mean, std
        self._moments = None
        # the band in this pair's indices: lo < j - i < hi
        shift = self.start - c.start
        self.band = None if c.band is None else (c.band[0] + shift, c.band[1] + shift)

    def _moments_of(self):
        if self._moments is None:
            self._moments = _moments(self.series, self._m, self._mean, self._std)
        return self._moments

    mean = property(lambda self: self._moments_of()[0])
    std = property(lambda self: self._moments_of()[1])
    moment_err = property(lambda self: self._moments_of()[2])


class RowTable:
    """What is known of one window's dimension against the rows of later windows.

    Per stream position of a row's subsequence: ``[lo_low, lo_up]`` holds its smallest distance
    to the window's allowed subsequences outside the band, ``lo_up`` that of column ``lo_j``
    (exact when ``lo_exact``); ``[hi_low, hi_up]`` its largest (exact when ``hi_exact``).
    Windows come in stream order (change points are decided in order): positions before the
    current window's first are dropped.

    The fields are views of buffers that cover more positions than a window has: a later
    window, which starts further on in the stream, only moves the views (entries no view has
    covered are still zero). The buffers are made anew, twice a window long, only when the
    views would leave them or go back. A rebase of the recording's (2900 of them) cost 54 us
    as nine new arrays and their copies, about 5 us so.
    """

    _FIELDS = (("known", bool), ("lo_low", float), ("lo_up", float), ("lo_j", np.intp),
               ("lo_exact", bool), ("lo_out", float), ("hi_low", float), ("hi_up", float),
               ("hi_exact", bool))

    def __init__(self) -> None:
        self.first = 0
        self._origin = 0  # the stream position of the buffers' first entry
        self._high = 0  # past the last entry of the buffers any view has covered
        self._buffers = [np.zeros(0, dtype=dtype) for _, dtype in self._FIELDS]
        self._view(0, 0)

    def _view(self, lo: int, hi: int) -> None:
        """Point the fields at the buffers' entries ``[lo, hi)``."""
        for (name, _), buf in zip(self._FIELDS, self._buffers, strict=True):
            setattr(self, name, buf[lo:hi])

    def rebase(self, first: int, n: int) -> RowTable:
        """Cover positions ``[first, first + n)``, row i at ``first + i``; return self."""
        old_lo, old_n = self.first, self.known.size
        if first == old_lo and n == old_n:
            return self
        origin = self._origin
        if old_lo <= first and first + n - origin <= self._buffers[0].size:
            # what lies past the old views and was written by an earlier, longer one is cleared
            a, b = max(old_lo + old_n, first) - origin, min(first + n - origin, self._high)
            if b > a:
                for buf in self._buffers:
                    buf[a:b] = 0
        else:
            old = self._buffers
            self._buffers = [np.zeros(2 * n, dtype=dtype) for _, dtype in self._FIELDS]
            self._origin, self._high = first, 0
            lo, hi = max(first, old_lo), min(first + n, old_lo + old_n)
            if hi > lo:
                for buf, was in zip(self._buffers, old, strict=True):
                    buf[lo - first : hi - first] = was[lo - origin : hi - origin]
        self.first = first
        lo = first - self._origin
        self._high = max(self._high, lo + n)
        self._view(lo, lo + n)
        return self


class _MotifKernel:
    """One call of `motif_extrema`: the rows' intervals (in the table) and their resolution."""

    def __init__(self, side: _Rows, c: MotifColumns, known: RowTable) -> None:
        self.side, self.c, self.known, self.band = side, c, known, side.band

    # -------------------------------------------------------------- bounds on G's rounding
    def _err_row(self, rows: np.ndarray, u: float) -> np.ndarray:
        """Bound on ``|G - G_exact|`` of each row over every column (u: the unit roundoff)."""
        c, sq_a = self.c, self.side.sum_sq[rows]
        return 1.01 * (c.m + 4) * u * (np.sqrt(sq_a) * c.norm_max + c.half_max) \
            + 1e-12 * (1.0 + sq_a + 2.0 * c.half_max)

    def _err(self, rows: np.ndarray, j: np.ndarray, u: float) -> np.ndarray:
        """Bound on ``|G - G_exact|`` of the pairs ``(rows[k], cols[j[k]])``."""
        c, sq_a = self.c, self.side.sum_sq[rows]
        return 1.01 * (c.m + 4) * u * (np.sqrt(sq_a) * c.norm[j] + c.half[j]) \
            + 1e-12 * (1.0 + sq_a + 2.0 * c.half_max)

    def exact(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Return the distances of the pairs ``(i[k], j[k])`` on the raw series."""
        diff = self.side.raw[i] - self.c.raw[j]
        return np.einsum("ij,ij->i", diff, diff) / self.c.m

    # -------------------------------------------------------------- what is known
    def smallest(self, rows: np.ndarray) -> tuple[float, int]:
        """Return the smallest distance of a pair found in `rows`, and its row."""
        have = rows[self.known.known[rows]]
        if have.size == 0:
            return np.inf, -1
        at = int(np.argmin(self.known.lo_up[have]))
        return float(self.known.lo_up[have[at]]), int(have[at])

    def settle(self, want: np.ndarray, rows: np.ndarray, all_wanted: bool) -> tuple[float, int]:
        """Make exact the minima that count; return the smallest distance and its row.

        Those are the wanted rows' (all, or those that can hold the smallest of them) and the
        known rows' that can hold the smallest distance of all. The row is -1 when nothing
        needed resolving (callers want the distance).
        """
        k_ = self.known
        if not all_wanted and want.size:
            want = want[k_.lo_low[want] <= k_.lo_up[want].min()]
        have = rows[k_.known[rows]]
        todo = np.zeros(k_.known.size, dtype=bool)
        todo[want] = True
        low = float(k_.lo_up[have].min()) if have.size else np.inf
        if low > 0.0:  # nothing is below 0
            todo[have[k_.lo_low[have] <= low]] = True
        todo &= ~k_.lo_exact
        todo = np.flatnonzero(todo)
        if not todo.size:  # nothing resolved: the smallest is the one known
            return low, -1
        # what each row's minimum is needed for: at most the smallest known, and for the
        # wanted rows at most the smallest wanted (each, when all are wanted)
        bounds = np.full(k_.known.size, low)
        if want.size:
            bounds[want] = np.inf if all_wanted else max(float(k_.lo_up[want].min()), low)
        self.resolve_min(todo, bounds[todo])
        return self.smallest(rows)

    def settle_largest(self, rows: np.ndarray) -> float:
        """Resolve the rows that can hold the largest distance; return it."""
        k_ = self.known
        high = float(k_.hi_low[rows].max())
        self.resolve_max(rows[(k_.hi_up[rows] >= high) & ~k_.hi_exact[rows]])
        return float(k_.hi_up[rows[k_.hi_exact[rows]]].max(initial=high))

    # -------------------------------------------------------------- float32 pass
    def scan(self, rows: np.ndarray) -> None:
        """Give `rows` their intervals from a float32 product (exact where every pair is banned).

        The rows that count are made exact afterwards (`settle`: a float64 product, then the
        pairs within its rounding bound re-scored). Before, the pairs within float32's bound of
        each row's best were re-scored here; on a session's stream those were many (held
        commands, steady distances: near-equal pairs) and the float64 product was cheaper.
        """
        if rows.size == 0:
            return
        side, c, k_, m, cols = self.side, self.c, self.known, self.c.m, self.c.cols
        left = _augmented(side.sub[rows], None, right=False)
        right = c.right(np.float32)
        block = np.empty((min(_BLOCK_ROWS, rows.size), cols.size), dtype=np.float32)
        with one_blas_thread():
            for r0 in range(0, rows.size, _BLOCK_ROWS):
                span = slice(r0, min(r0 + _BLOCK_ROWS, rows.size))
                r = rows[span]
                g = block[: r.size]
                np.matmul(left[span], right, out=g)
                at = np.arange(r.size)
                e_row = self._err_row(r, _U32)
                sq_a = side.sum_sq[r]
                if c.want_max:  # the largest distance, around the smallest G
                    low_j = g.argmin(axis=1)
                    k_.hi_low[r] = self.exact(r, cols[low_j])
                    g_min = g[at, low_j].astype(np.float64)
                    k_.hi_up[r] = (sq_a - 2.0 * (g_min - e_row)) / m * c.sq * (1 + 1e-12)
                    k_.hi_exact[r] = False
                if self.band is not None:
                    _fill_band_at(g, r, cols, self.band, -np.inf)
                top = g.argmax(axis=1)
                g_max = g[at, top].astype(np.float64)
                banned = np.isinf(g_max)
                # A row whose best lies clear of its second best by more than both errors has
                # that pair as its exact minimum: nothing is left to resolve (3 rows in 4 of a
                # session's stream; the others hold near-equal pairs).
                g[at, top] = -np.inf
                with np.errstate(invalid="ignore"):  # a banned row: -inf - -inf, not clear
                    clear = ~banned & (g_max - g.max(axis=1).astype(np.float64) > 2.0 * e_row)
                lo_up = np.where(banned, np.inf, self.exact(r, cols[top]))
                k_.lo_up[r] = lo_up
                k_.lo_low[r] = np.where(banned, np.inf, np.where(
                    clear, lo_up, (sq_a - 2.0 * (g_max + e_row)) / m * c.sq * (1 - 1e-12)))
                k_.lo_j[r] = cols[top]
                k_.lo_exact[r], k_.known[r], k_.lo_out[r] = banned | clear, True, np.inf

    # -------------------------------------------------------------- float64 resolution
    def _products64(self, rows: np.ndarray) -> np.ndarray:
        with one_blas_thread():
            return _augmented(self.side.sub[rows], None, right=False, dtype=np.float64) \
                @ self.c.right(np.float64)

    def resolve_min(self, rows: np.ndarray, bounds: np.ndarray) -> None:
        """Make exact the minima of `rows` (known) that are at most `bounds` (one per row).

        A float64 product over each block's run of columns (as in `_scan_below`: those whose
        mean allows a distance of at most the block's bound), then the pairs within float64's
        rounding bound of each row's best re-scored exactly on the raw series (ties: the
        smallest column). The run's minimum is the row's when it lies below every column left
        out (``lo_out``); otherwise the row's minimum lies above its bound, and the row keeps an
        interval.
        """
        side, c, k_ = self.side, self.c, self.known
        order = np.argsort(side.mean[rows], kind="stable")
        rows, bounds = rows[order], bounds[order]
        mu = side.mean[rows]
        right = c.right_by_mean(np.float64)
        left = _augmented(side.sub[rows], None, right=False, dtype=np.float64)
        for r0 in range(0, rows.size, _BLOCK_ROWS):
            span = slice(r0, r0 + _BLOCK_ROWS)
            r = rows[span]
            c0, c1, out = self._run(mu[span], float(bounds[span].max()))
            if c1 <= c0:
                k_.lo_low[r] = np.maximum(k_.lo_low[r], out)
                k_.lo_out[r] = out
                continue
            with one_blas_thread():
                g = left[span] @ right[:, c0:c1]
            cols = c.by_mean[c0:c1]
            banned = None if self.band is None else _in_band(cols, r, *self.band)
            if banned is not None:
                np.putmask(g, banned, -np.inf)
            top = g.argmax(axis=1)
            floor = g[np.arange(r.size), top] - self._err(r, c.pos_by_mean[c0 + top], _U64) \
                - self._err_row(r, _U64)
            # rows all of whose pairs in the run are trivial matches: their minimum is out
            none = np.isneginf(floor)
            if none.any():
                rn = r[none]
                k_.lo_low[rn] = np.maximum(k_.lo_low[rn], out)
                k_.lo_exact[rn], k_.lo_out[rn] = out == np.inf, out
                if out == np.inf:
                    k_.lo_up[rn] = np.inf
                floor[none] = np.inf
            k, j = np.nonzero(g >= floor[:, None])
            if k.size == 0:
                continue
            j = cols[j]
            vals = self.exact(r[k], j)
            order = np.lexsort((j, vals, k))  # per row: the smallest distance, then column
            ks = k[order]
            first = order[np.concatenate(([True], ks[1:] != ks[:-1]))]  # each row's first
            at, found, col = k[first], vals[first], j[first]
            rf = r[at]
            exact = found < out  # below every column left out
            better = exact | (found < k_.lo_up[rf])
            k_.lo_up[rf] = np.where(better, found, k_.lo_up[rf])
            k_.lo_j[rf] = np.where(better, col, k_.lo_j[rf])
            k_.lo_low[rf] = np.where(exact, found,
                                     np.maximum(k_.lo_low[rf], np.minimum(found, out)))
            k_.lo_exact[rf] = exact
            k_.lo_out[rf] = np.where(exact, np.inf, out)

    def _run(self, mu_r: np.ndarray, bound: float) -> tuple[int, int, float]:
        """Return the run of columns ``[c0, c1)`` (in mean order) of rows of means `mu_r`.

        The rows (sorted by mean) need these columns for distances of at most `bound`; `out`
        (above `bound`) is a lower bound on their distances to the columns left out: the means'
        bound of the nearest of them on either side.
        """
        c = self.c
        err = c.moment_err + self.side.moment_err
        means = c.mean_sorted
        lo, hi = float(mu_r[0]), float(mu_r[-1])
        if bound == np.inf:
            return 0, means.size, np.inf
        reach = math.sqrt(bound) * (1 + 1e-6) + 2.0 * err
        c0 = int(np.searchsorted(means, lo - reach, side="left"))
        c1 = int(np.searchsorted(means, hi + reach, side="right"))
        gap = min(lo - float(means[c0 - 1]) if c0 > 0 else np.inf,
                  float(means[c1]) - hi if c1 < means.size else np.inf)
        return c0, c1, max(gap - err, 0.0) ** 2 * (1 - 1e-9)

    def resolve_max(self, rows: np.ndarray) -> None:
        """Make the maxima of `rows` (known) exact."""
        k_, cols = self.known, self.c.cols
        for r0 in range(0, rows.size, _BLOCK_ROWS):
            r = rows[r0 : r0 + _BLOCK_ROWS]
            g = self._products64(r)
            at = np.arange(r.size)
            low = g.argmin(axis=1)
            ceil = g[at, low] + self._err(r, low, _U64) + self._err_row(r, _U64)
            k, j = np.nonzero(g <= ceil[:, None])
            high = np.full(r.size, -np.inf)
            np.maximum.at(high, k, self.exact(r[k], cols[j]))
            k_.hi_low[r] = k_.hi_up[r] = high
            k_.hi_exact[r] = True


def _guess(kernels: list[_MotifKernel], rows_d: list[np.ndarray],
           wanted_d: list[np.ndarray]) -> list[tuple[float, float]]:
    """Guess the smallest distance of each dimension's rows, and of its wanted rows, from above.

    The exact distances of a quarter of the rows (neighbours have close means) to the two
    columns of the closest means, outside the band; per dimension the smallest of them and the
    smallest of the wanted rows' (inf where none). All dimensions' pairs are scored at once, on
    the concatenated raw series (the same numbers as one dimension at a time).
    """
    m, band = kernels[0].c.m, kernels[0].band
    rows_d = [rows[::4] for rows in rows_d]
    pos = np.concatenate([np.searchsorted(k.c.mean_sorted, k.side.mean[r])
                          for k, r in zip(kernels, rows_d, strict=True)])
    wanted = np.concatenate([w[r] for w, r in zip(wanted_d, rows_d, strict=True)])
    dim = np.repeat(np.arange(len(kernels)), [r.size for r in rows_d])
    n_cols = np.array([k.c.cols.size for k in kernels])[dim]
    col_off = np.concatenate(([0], np.cumsum([k.c.cols.size for k in kernels])[:-1]))[dim]
    by_mean = np.concatenate([k.c.by_mean for k in kernels])
    i = np.tile(np.concatenate(rows_d), 2)
    j = by_mean[np.tile(col_off, 2) + np.clip(np.concatenate([pos - 1, pos]), 0,
                                              np.tile(n_cols, 2) - 1)]
    dim, wanted = np.tile(dim, 2), np.tile(wanted, 2)
    if band is not None:
        lag = j - i
        keep = (lag <= band[0]) | (lag >= band[1])
        i, j, dim, wanted = i[keep], j[keep], dim[keep], wanted[keep]
    # the pairs' distances as `_MotifKernel.exact`'s, on the series laid end to end
    a = np.concatenate([k.side.series for k in kernels])
    b = np.concatenate([k.c.series for k in kernels])
    a_off = np.concatenate(([0], np.cumsum([k.side.series.size for k in kernels])[:-1]))
    b_off = np.concatenate(([0], np.cumsum([k.c.series.size for k in kernels])[:-1]))
    diff = _windows(a, m)[a_off[dim] + i] - _windows(b, m)[b_off[dim] + j]
    d = np.einsum("ij,ij->i", diff, diff) / m
    low, low_want = np.full(len(kernels), np.inf), np.full(len(kernels), np.inf)
    np.minimum.at(low, dim, d)
    np.minimum.at(low_want, dim[wanted], d[wanted])
    return list(zip(low.tolist(), low_want.tolist(), strict=True))


def _could_hold(kernels: list[_MotifKernel], rows_d: list[np.ndarray],
                lows: list[float]) -> list[np.ndarray]:
    """Return each dimension's rows whose moments allow a distance of its `low` or less.

    ``d >= (mu_i - mu_j)^2 + (s_i - s_j)^2``, with the gaps to the nearest of the columns'
    means and to the nearest of their deviations (each sorted, found by bisection), widened by
    the moments' rounding. All dimensions' rows are tested at once, the columns' moments laid
    end to end.
    """
    gaps = []
    for values, ys in (("mean", "mean_sorted"), ("std", "std_sorted")):
        x_d = [getattr(k.side, values)[r] for k, r in zip(kernels, rows_d, strict=True)]
        ys_d = [getattr(k.c, ys) for k in kernels]
        at = np.concatenate([np.searchsorted(y, x) for y, x in zip(ys_d, x_d, strict=True)])
        dim = np.repeat(np.arange(len(kernels)), [x.size for x in x_d])
        size = np.array([y.size for y in ys_d])[dim]
        base = np.concatenate(([0], np.cumsum([y.size for y in ys_d])[:-1]))[dim]
        x, ys = np.concatenate(x_d), np.concatenate(ys_d)
        below, above = ys[base + np.maximum(at - 1, 0)], ys[base + np.minimum(at, size - 1)]
        gaps.append(np.minimum(np.abs(x - below), np.abs(x - above)))
    err = np.array([k.c.moment_err + k.side.moment_err for k in kernels])[dim]
    gap_mu, gap_s = (np.maximum(gap - err, 0.0) for gap in gaps)
    keep = np.maximum(gap_mu, gap_s) ** 2 * (1 - 1e-9) <= np.array(lows)[dim]
    span = np.concatenate(([0], np.cumsum([r.size for r in rows_d])))
    return [r[keep[span[d] : span[d + 1]]] for d, r in enumerate(rows_d)]


def _scan_below(jobs: list[tuple[_MotifKernel, np.ndarray, np.ndarray, float, float]]
                ) -> list[float]:
    """Give rows intervals for their minima, computing only pairs that can count.

    Each job is one dimension's ``(kernel, rows, wanted, bound_want, bound)``. `bound` is a
    distance some pair attains (or inf): the smallest distance lies at or below it.
    `bound_want` (at least `bound`) is the same for the rows flagged `wanted`, whose smallest
    minimum is wanted. A pair's distance is at least ``(mu_i - mu_j)^2`` (its means' gap), so
    with the columns in the order of their means a block of rows of close means needs only the
    columns in one run: those whose mean lies within the square root of the block's bound
    (widened by the moments' rounding) of the block's means. The others' distances are above the
    bound: a row's lower bound is the smaller of its run's float32 one and the means' bound of
    the nearest columns left out (``lo_out``), and the row is exact only when its run's best is
    clear of its second best (as in `_MotifKernel.scan`) and below the columns left out. Each
    dimension's rows, in the order of their means, are cut into tiles of `_TILE_ROWS`, each
    computed against the union of its rows' runs. Returns each job's `bound` lowered by its
    rows' exact bests. On the recorded session stream this computes 86 M pairs where `scan`
    computed 450 M (0.4 % of those have a moments' bound below what they are needed for: most
    of the rest is the tiles' union of runs).

    The jobs share a band and ŵ (the dimensions of one window pair): their runs, bounds and
    intervals are one set of numpy calls for all, the products and their reductions one per
    dimension (`_scan_tiles`); the numbers are those of one dimension at a time. On the
    recorded session stream: 2.3 s → 2.1 s for 2900 dimensions in 369 calls.
    """
    lows = [job[4] for job in jobs]
    live = [k for k, job in enumerate(jobs) if job[1].size]
    if not live:
        return lows
    kernels = [jobs[k][0] for k in live]
    # per dimension: its rows in the order of their means, and each row's run of columns
    rows_d, mu_d, first_d, stop_d, err_d = [], [], [], [], []
    for k in live:
        kernel, rows, wanted, bound_want, bound = jobs[k]
        side, c = kernel.side, kernel.c
        order = np.argsort(side.mean[rows], kind="stable")
        rows, wanted = rows[order], wanted[order]
        mu = side.mean[rows]
        err = c.moment_err + side.moment_err
        reach = np.sqrt(np.where(wanted, bound_want, bound)) * (1 + 1e-6) + 2.0 * err
        first_d.append(np.searchsorted(c.mean_sorted, mu - reach, side="left"))
        stop_d.append(np.searchsorted(c.mean_sorted, mu + reach, side="right"))
        rows_d.append(rows)
        mu_d.append(mu)
        err_d.append(err)
    n_d = np.array([r.size for r in rows_d])
    tiles_d = -(-n_d // _TILE_ROWS)
    cols_d = np.array([kernel.c.cols.size for kernel in kernels])
    row_off, tile_off, col_off = (np.concatenate(([0], np.cumsum(x)[:-1]))
                                  for x in (n_d, tiles_d, cols_d))
    n, n_tiles = int(n_d.sum()), int(tiles_d.sum())
    dim_row = np.repeat(np.arange(len(live)), n_d)
    dim_tile = np.repeat(np.arange(len(live)), tiles_d)
    local = np.arange(n) - row_off[dim_row]  # a row's place among its dimension's
    tile = tile_off[dim_row] + local // _TILE_ROWS
    starts = row_off[dim_tile] + (np.arange(n_tiles) - tile_off[dim_tile]) * _TILE_ROWS
    mu = np.concatenate(mu_d)
    # one run for every tile: the union of its rows' runs
    tile_first = np.minimum.reduceat(np.concatenate(first_d), starts)
    tile_stop = np.maximum(np.maximum.reduceat(np.concatenate(stop_d), starts), tile_first)
    runs = tile_stop - tile_first
    # the bound on the columns left out: the nearest on either side of the tile's run
    means = np.concatenate([kernel.c.mean_sorted for kernel in kernels])
    base, n_cols = col_off[dim_tile], cols_d[dim_tile]
    below = np.where(tile_first > 0, means[base + np.maximum(tile_first - 1, 0)], -np.inf)
    above = np.where(tile_stop < n_cols, means[base + np.minimum(tile_stop, n_cols - 1)],
                     np.inf)
    gap = np.minimum(mu - below[tile], above[tile] - mu)
    out = np.maximum(gap - np.array(err_d)[dim_row], 0.0) ** 2 * (1 - 1e-9)
    j, lo_up, low32, clear, banned = _scan_tiles(
        kernels, rows_d, np.concatenate((tile_off, [n_tiles])), tile_first, tile_stop, runs)
    lo_low = np.minimum(low32, out)
    exact = (clear & (lo_up < out)) | (banned & (out == np.inf))
    for d, k in enumerate(live):
        k_, r, span = kernels[d].known, rows_d[d], slice(row_off[d], row_off[d] + n_d[d])
        k_.lo_up[r], k_.lo_out[r], k_.lo_low[r] = lo_up[span], out[span], lo_low[span]
        k_.lo_j[r], k_.lo_exact[r], k_.known[r] = j[span], exact[span], True
        lows[k] = min(lows[k], float(lo_up[span].min()))
    return lows


def _scan_tiles(kernels, rows_d, tile_at, tile_first, tile_stop, runs):
    """`_scan_below`'s float32 pass: each row's best column in its tile's run, and its interval.

    Returns per row (all dimensions' rows one after another): the best column ``j``, its exact
    distance ``lo_up`` (inf when banned), the float32 lower bound ``low32`` (``lo_up`` when
    clear), whether the best is clear of the second best, and whether the band bans every pair
    of the run. Each tile's product is its own (its rows against its run of its dimension's
    columns), but the tiles of all dimensions are laid, by the width of their runs, in a few
    arrays (`_WIDTH_CLASSES`), each padded to its widest run: the band's mask and the
    reductions are a few numpy calls for all dimensions, over less padding than one array per
    dimension padded to its widest run (on the recorded session stream, tiles of 32 rows:
    143 M padded pairs instead of 207 M, for 97 M computed; of 16 rows: 96 M padded, 60 M
    computed). The numbers are those of one dimension at a time: the same products, and a
    row's places past its run are -inf either way.
    """
    m, band = kernels[0].c.m, kernels[0].band
    n_d = np.array([r.size for r in rows_d])
    n = int(n_d.sum())
    j = np.zeros(n, dtype=np.intp)
    g_max, second = np.full(n, -np.inf, dtype=np.float32), np.full(n, -np.inf, dtype=np.float32)
    lo_up = np.full(n, np.inf)
    n_dims = len(kernels)
    tiles_d = np.diff(tile_at)
    dim_tile = np.repeat(np.arange(n_dims), tiles_d)
    # a dimension none of whose rows needs a column is left as it is: banned, j = 0
    width_d = np.maximum.reduceat(runs, tile_at[:-1]) if runs.size else np.zeros(0, np.intp)
    live = width_d[dim_tile] > 0
    if not live.any():
        return _scan_intervals(kernels, rows_d, m, j, g_max, second, lo_up)
    row_off = np.concatenate(([0], np.cumsum(n_d)[:-1]))
    rows = np.concatenate(rows_d)
    # the series of all dimensions laid end to end: a row's subsequence is one gather for all
    units = [k.side.unit for k in kernels]
    a_off = np.concatenate(([0], np.cumsum([u.size for u in units])[:-1]))
    unit = _windows(np.concatenate(units), m)
    n_cols = np.array([k.c.cols.size for k in kernels])
    col_off = np.concatenate(([0], np.cumsum(n_cols)[:-1]))
    by_mean = np.concatenate([k.c.by_mean for k in kernels])
    rights = [k.c.right_by_mean(np.float32) for k in kernels]
    # the live tiles, by width class; a tile's rows (the last repeated to fill it)
    tiles = np.flatnonzero(live)
    cls = np.searchsorted(_WIDTH_CLASSES, runs[tiles])
    tiles = tiles[np.argsort(cls, kind="stable")]
    cls = np.sort(cls)
    td = dim_tile[tiles]
    local0 = (tiles - tile_at[td]) * _TILE_ROWS  # the tile's first row among its dimension's
    local = local0[:, None] + np.arange(_TILE_ROWS)  # (tiles, rows)
    valid = local < n_d[td][:, None]
    at_row = row_off[td][:, None] + np.minimum(local, n_d[td][:, None] - 1)
    tile_rows = rows[at_row]
    left = _augmented(unit[a_off[td][:, None] + tile_rows].reshape(-1, m), None,
                      right=False).reshape(tiles.size, _TILE_ROWS, m + 1)
    firsts, stops = tile_first[tiles], tile_stop[tiles]
    bounds = np.flatnonzero(np.diff(cls)) + 1
    for lo_t, hi_t in zip([0, *bounds.tolist()], [*bounds.tolist(), tiles.size], strict=True):
        t_span = slice(lo_t, hi_t)
        width = max(1, int(runs[tiles[t_span]].max()))
        n_t = hi_t - lo_t
        g = np.full((n_t, _TILE_ROWS, width), -np.inf, dtype=np.float32)
        for t, (d, c0, c1) in enumerate(zip(td[t_span].tolist(), firsts[t_span].tolist(),
                                             stops[t_span].tolist(), strict=True)):
            if c1 > c0:
                np.matmul(left[lo_t + t], rights[d][:, c0:c1], out=g[t, :, : c1 - c0])
        # (tiles, width): the columns at the places of each tile's run
        dd = td[t_span]
        at_col = np.minimum(firsts[t_span, None] + np.arange(width), n_cols[dd][:, None] - 1)
        col_of = by_mean[col_off[dd][:, None] + at_col]
        if band is not None:
            banned = _in_band(col_of, tile_rows[t_span], *band)
            if banned is not None:  # putmask: half the time of copyto(where=), same writes
                np.putmask(g, banned, -np.inf)
        g = g.reshape(n_t * _TILE_ROWS, width)
        at = np.arange(g.shape[0])
        best = g.argmax(axis=1)
        top = g[at, best]
        g[at, best] = -np.inf
        ok = valid[t_span].reshape(-1)
        dest = at_row[t_span].reshape(-1)[ok]
        g_max[dest] = top[ok]
        second[dest] = g.max(axis=1)[ok]
        j[dest] = col_of[at // _TILE_ROWS, best][ok]
    # the exact distances of every live row's best, on the raw series laid end to end
    dim_row = np.repeat(np.arange(n_dims), n_d)
    now = np.flatnonzero((width_d > 0)[dim_row])
    raw_a = [k.side.series for k in kernels]
    raw_b = [k.c.series for k in kernels]
    ra_off = np.concatenate(([0], np.cumsum([x.size for x in raw_a])[:-1]))
    rb_off = np.concatenate(([0], np.cumsum([x.size for x in raw_b])[:-1]))
    dn = dim_row[now]
    diff = _windows(np.concatenate(raw_a), m)[ra_off[dn] + rows[now]] \
        - _windows(np.concatenate(raw_b), m)[rb_off[dn] + j[now]]
    lo_up[now] = np.einsum("ij,ij->i", diff, diff) / m
    return _scan_intervals(kernels, rows_d, m, j, g_max, second, lo_up)


def _scan_intervals(kernels, rows_d, m, j, g_max, second, lo_up):
    """`_scan_tiles`' intervals from each row's two best float32 values and its best's distance."""
    g_max = g_max.astype(np.float64)
    banned = np.isinf(g_max)  # every pair of the run is a trivial match
    # per row: its dimension's constants, and the bound on G's rounding (`_err_row`)
    dim_row = np.repeat(np.arange(len(kernels)), [r.size for r in rows_d])
    norm_max, half_max, sq = (np.array([getattr(kernel.c, name) for kernel in kernels])[dim_row]
                              for name in ("norm_max", "half_max", "sq"))
    sq_a = np.concatenate([kernel.side.sum_sq[r] for kernel, r in zip(kernels, rows_d,
                                                                     strict=True)])
    e_row = 1.01 * (m + 4) * _U32 * (np.sqrt(sq_a) * norm_max + half_max) \
        + 1e-12 * (1.0 + sq_a + 2.0 * half_max)
    with np.errstate(invalid="ignore"):  # a banned row: -inf - -inf, not clear
        clear = ~banned & (g_max - second.astype(np.float64) > 2.0 * e_row)
    lo_up = np.where(banned, np.inf, lo_up)
    low32 = np.where(banned, np.inf, np.where(
        clear, lo_up, (sq_a - 2.0 * (g_max + e_row)) / m * sq * (1 - 1e-12)))
    return j, lo_up, low32, clear, banned


def _in_band(cols: np.ndarray, rows: np.ndarray, lo: int, hi: int) -> np.ndarray | None:
    """Whether ``lo < cols[..., p] - rows[..., r] < hi``, shaped ``(..., rows, places)``.

    None when no pair can be (the extremes of `cols` and `rows` say so): most window pairs lie
    apart in the stream.

    As one unsigned comparison, ``0 <= lag - lo - 1 < hi - lo - 1``, of lags in int16 when
    every one fits (windows of fewer than 16384 subsequences, whose band lies near them) and in
    int32 otherwise: the mask covers every pair of the rows and columns that meet the band,
    some 110 M pairs on the recorded session stream, and narrower lags are cheaper to write and
    compare (int16 a third less time than int32, int32 half that of two int64 comparisons).
    """
    first = rows.astype(np.int64) + (lo + 1)
    col_lo, col_hi, first_lo, first_hi = (int(cols.min()), int(cols.max()), int(first.min()),
                                          int(first.max()))
    if col_hi < first_lo or col_lo - first_hi >= hi - lo - 1:
        return None
    if hi - lo - 1 < 2**15 and col_lo >= 0 and col_hi < 2**14 and -(2**14) < first_lo \
            and first_hi < 2**14:
        lag = cols.astype(np.int16)[..., None, :] - first.astype(np.int16)[..., :, None]
        return lag.view(np.uint16) < hi - lo - 1
    lag = cols.astype(np.int32)[..., None, :] - first.astype(np.int32)[..., :, None]
    return lag.view(np.uint32) < hi - lo - 1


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


def _augmented(sub: np.ndarray, sq: np.ndarray | None, *, right: bool,
               dtype=np.float32) -> np.ndarray:
    """``[sub, 1]`` (left) or ``[sub, -sq / 2]`` (right), in float32 (see `_row_minima`)."""
    out = np.empty((sub.shape[0], sub.shape[1] + 1), dtype=dtype)
    out[:, :-1] = sub
    out[:, -1] = -0.5 * sq if right else 1.0
    return out


def _sliding_sum(x: np.ndarray, m: int) -> np.ndarray:
    csum = np.empty(x.shape[0] + 1)
    csum[0] = 0.0
    np.cumsum(x, out=csum[1:])
    return csum[m:] - csum[:-m]


def _exact(sub_a: np.ndarray, sub_b: np.ndarray, rows: np.ndarray, cols: np.ndarray, m: int):
    diff = sub_a[rows] - sub_b[cols]
    return np.einsum("ij,ij->i", diff, diff) / m


def _fill_band_at(g: np.ndarray, rows: np.ndarray, cols: np.ndarray, exclude: tuple[int, int],
                  value: float) -> None:
    """Set ``g[k, c] = value`` where ``lo < cols[c] - rows[k] < hi`` (the trivial-match band).

    `g` has one row per entry of `rows` and one column per entry of `cols` (increasing, as the
    allowed subsequences of the sparse kernel): each row's band is one run of columns, found by
    bisection and written as a slice (cheaper, at these sizes, than flat indices for all rows).
    """
    lo, hi = exclude
    start = np.searchsorted(cols, rows + lo, side="right")
    stop = np.searchsorted(cols, rows + hi, side="left")
    hit = np.flatnonzero(stop > start)  # often none: the two windows lie apart in the stream
    for k, c0, c1 in zip(hit.tolist(), start[hit].tolist(), stop[hit].tolist(), strict=True):
        g[k, c0:c1] = value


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
