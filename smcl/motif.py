"""Incremental constrained motif discovery, CMD (paper: Algorithm 2 and its section).

The new window ``w_new`` cut around a change point is compared with every window ``w`` of the
working memory, one dimension at a time:

1. all distances between the ŵ-long subsequences of the two (ŵ = α·L_min) give the seed pair (the
   minimum, ``d_n``) and the largest distance ``d_x`` (lines 6-11);
2. the seed pair is extended while the mean point-wise distance of the pair stays below
   ``ζ (d_x - d_n) + d_n`` and its length below L_max (lines 12-13);
3. a pair that reaches L_min is a one-dimensional motif (lines 14-18).

The one-dimensional motifs found in the same time frame are then ANDed into one multidimensional
motif (line 19); its kind is perceptual (sensors only), motor (motors only) or sensorimotor (both),
and only sensorimotor motifs become concepts (lines 20-21).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from smcl.concept import Concept
from smcl.distance import MotifColumns, motif_extrema_many, one_blas_thread
from smcl.memory import Window

__all__ = [
    "CMDResult",
    "DimMotif",
    "Motif",
    "constrained_motif_discovery",
    "extend_seed",
    "motif_to_concept",
    "same_instance",
]


# A dimension joins a motif's time frame only if it moves over at least this share of it.
_MIN_MOVING = 0.25

# Two stretches of the stream overlapping by this share of the shorter are the same instance:
# distinct occurrences of a pattern do not overlap at all; pieces of one occurrence seen from two
# change points (or two frames of one motif) overlap partly.
SAME_STRETCH = 0.25


@dataclass(frozen=True)
class DimMotif:
    """A motif in one dimension: ``w_new[i0:i1]`` is similar to ``w[j0:j1]`` (same length)."""

    dim: int
    i0: int
    i1: int
    j0: int
    j1: int
    distance: float

    @property
    def length(self) -> int:
        """Its length in samples."""
        return self.i1 - self.i0

    @property
    def lag(self) -> int:
        """``j0 - i0``: where the pair sits in ``w`` relative to ``w_new``."""
        return self.j0 - self.i0


@dataclass(frozen=True)
class Motif:
    """A multidimensional motif: the AND of one-dimensional motifs over their common range.

    Attributes
    ----------
    kind : str
        ``"perceptual"``, ``"motor"`` or ``"sensorimotor"`` (from `dims` before any constant
        motor dimension is put back).
    dims : tuple of int
        Its dimensions, including the constant motor dimensions put back.
    constant_dims : tuple of int
        The constant motor dimensions put back.
    i0, i1, j0, j1 : int
        Its range in ``w_new`` and in ``w``.
    x, y : numpy.ndarray, shape (i1 - i0, len(dims))
        The two instances.
    """

    kind: str
    dims: tuple[int, ...]
    constant_dims: tuple[int, ...]
    i0: int
    i1: int
    j0: int
    j1: int
    x: np.ndarray
    y: np.ndarray


@dataclass
class CMDResult:
    """What one CMD call found.

    Attributes
    ----------
    partner : Window or None
        The working-memory window the sensorimotor motif(s) were found with (the first, when
        several).
    motifs : list of Motif
        The sensorimotor motifs (each becomes a concept).
    partners : list of Window
        The working-memory window each motif was found with.
    dropped : dict
        Counts of the motifs found and dropped: perceptual, motor, and sensorimotor ones whose
        instances are already explained (by a concept, or by a motif of this call).
    compared : int
        Windows compared.
    """

    partner: Window | None = None
    motifs: list[Motif] = field(default_factory=list)
    partners: list[Window] = field(default_factory=list)
    dropped: dict[str, int] = field(
        default_factory=lambda: {"perceptual": 0, "motor": 0, "explained": 0}
    )
    compared: int = 0

    @property
    def found(self) -> bool:
        """Whether a sensorimotor motif was found (Algorithm 2, line 20)."""
        return bool(self.motifs)


def constrained_motif_discovery(
    working: Sequence[Window],
    new: Window,
    *,
    n_sensors: int,
    l_min: int,
    l_max: int,
    w_hat: int,
    zeta: float,
    all_windows: bool = False,
    extension: str = "frontier",
    combine: str = "verify",
    max_seeds: int = 1,
    metric: str = "euclidean",
    lag_tol: int | None = None,
    seed_span: tuple[int, int] | None = None,
    complete_motor: bool = False,
    scale_quantile: float = 1.0,
    explained: Callable[[tuple[int, int]], bool] | None = None,
) -> CMDResult:
    """Run CMD (Algorithm 2) of a new window against the windows of the working memory.

    Parameters
    ----------
    working : sequence of Window
        W, oldest first.
    new : Window
        ``w_new``, the window around the current change point.
    n_sensors : int
        Dimensions ``0 .. n_sensors - 1`` are sensors, the rest motors.
    l_min, l_max : int
        Shortest and longest motif.
    w_hat : int
        Seed length ŵ = α·L_min (line 2).
    zeta : float
        Extension tolerance ζ (line 12).
    all_windows : bool
        Compare with every window of W, adding a motif for each (Algorithm 2's loop, line 3);
        False (default) stops at the first window that yields a sensorimotor motif, so that one
        change point creates at most one concept of the same pattern.
    extension : {"frontier", "frontier_gap", "mean", "mean_flat"}
        The test of line 12 while a pair is extended. ``"mean"`` (the paper's words): the mean
        point-wise distance of the whole extended pair stays below the threshold. ``"frontier"``
        (default): the distance of the ŵ-long subsequences at the growing end stays below it
        (the threshold was computed from ŵ-long distances); long silences in both windows cannot
        then dilute a mismatch. ``"frontier_gap"``: ``"frontier"``, with the frontier allowed
        above the threshold for up to ŵ steps in a row. ``"mean_flat"``: ``"mean"``, with the
        flat-bridging rule of ``"frontier"``.
    combine : {"verify", "intersect"}
        The AND of line 19. ``"intersect"``: one-dimensional motifs (each from its own seed) whose
        ranges in ``w_new`` share at least L_min samples and whose alignments agree within
        `lag_tol` are grouped over the intersection. ``"verify"`` (default): every
        one-dimensional motif, longest first, anchors a time frame; every other dimension joins
        when its pair over that frame, at the same alignment, is non-trivial in both windows and
        passes its own dimension's test.
    max_seeds : int
        Seeds tried per dimension, best first, until one extends to L_min. The paper tries one,
        the argmin (default); more help when an exact match of two unrelated motor switches hides
        a dimension's motif, which the ``"verify"`` AND mostly makes up for.
    metric : {"euclidean", "squared"}
        The distance the threshold of line 12 is computed in: the root of the mean point-wise
        distance (default; the motif literature's Euclidean distance, scaled by 1/sqrt(ŵ)), or the
        mean point-wise distance itself.
    lag_tol : int, optional
        Alignment tolerance of ``"intersect"``; default ``w_hat``.
    seed_span : (int, int), optional
        Seeds in ``w_new`` must start inside ``[seed_span[0], seed_span[1])`` (the change point's
        neighbourhood), so that the motif found is the pattern around the change. None (the
        paper's): anywhere. The threshold still comes from all pairs.
    complete_motor : bool
        A sensorimotor motif takes every motor dimension, also those whose own test failed over
        its frame, so that its concept holds (and is matched on) the whole motor command. False
        (the paper's): only the dimensions that passed, plus the constant ones put back.
    scale_quantile : float
        ``d_x`` of line 12 is this quantile of the ŵ-long pair distances (`pair_quantile`);
        1.0 (the paper's) is their maximum.
    explained : callable, optional
        ``explained((start, stop), dims)`` says whether a stretch of the stream already belongs
        to a concept, for a motif over the moving dimensions ``dims`` (a tuple; the constant motor
        dimensions put back are left out). A sensorimotor motif one of whose instances is
        explained is dropped (counted in ``dropped["explained"]``) and the search goes on with
        the next window.

    Returns
    -------
    CMDResult

    Notes
    -----
    Further choices where the paper is silent (see ``docs/learner.md``):

    - Constant dimensions of either window take no part (the paper: "a constant valued signal was
      always ignored as trivial"); flat ŵ-long subsequences cannot seed a motif, and the flat ends
      of an extended pair are trimmed, so that silence is never a motif by itself.
    - A one-dimensional motif that reaches an edge of either window is cut off there and is
      not accepted (the next seed is tried).
    - Pairs whose stream positions lie less than L_min apart are excluded (the trivial match of
      overlapping windows), and an extension stops before the two instances would overlap.
    - "Extend" adds one sample at a time, on the side (left or right) whose distance is smaller,
      and stops before the test of line 12 would fail, at L_max or at the windows' edges.
    - Constant motor dimensions are put back into a sensorimotor motif when they hold the same
      value in both windows (the paper: "reintegrated in the final concepts").
    """
    lag_tol = w_hat if lag_tol is None else lag_tol
    result = CMDResult()
    # the kernel's products run on one BLAS thread: set once for the whole call, not per product
    with one_blas_thread():
        for w in working:
            result.compared += 1
            motifs = _pair_motifs(new, w, n_sensors, l_min, l_max, w_hat, zeta, extension, combine,
                                  max_seeds, metric, lag_tol, seed_span, complete_motor,
                                  scale_quantile)
            found = False
            for motif in motifs:
                if motif.kind != "sensorimotor":
                    result.dropped[motif.kind] += 1
                    continue
                occs = ((new.start + motif.i0, new.start + motif.i1),
                        (w.start + motif.j0, w.start + motif.j1))
                taken = [(new.start + m.i0, new.start + m.i1) for m in result.motifs]
                taken += [(p.start + m.j0, p.start + m.j1)
                          for m, p in zip(result.motifs, result.partners, strict=True)]
                moving = tuple(d for d in motif.dims if d not in motif.constant_dims)
                if (explained is not None and any(explained(o, moving) for o in occs)) or any(
                        same_instance(o, t) for o in occs for t in taken):
                    result.dropped["explained"] += 1
                    continue
                result.motifs.append(motif)
                result.partners.append(w)
                found = True
            if found and result.partner is None:
                result.partner = w
            if found and not all_windows:
                break
    return result


def _pair_motifs(new, w, n_sensors, l_min, l_max, w_hat, zeta, extension, combine, max_seeds,
                 metric, lag_tol, seed_span=None, complete_motor=False,
                 scale_quantile=1.0) -> list[Motif]:
    dims = np.flatnonzero(~new.constant & ~w.constant)
    # nothing may seed a dimension flat in either window, and the AND needs both sides to move
    dims = dims[(~new.flat[dims]).any(axis=1) & (~w.flat[dims]).any(axis=1)]
    shift = new.start - w.start  # stream(w_new[i]) - stream(w[j]) = shift + i - j
    wanted = None  # the rows whose minima seed (the others only give d_n)
    if seed_span is not None:
        wanted = np.zeros(new.flat.shape[1], dtype=bool)
        wanted[max(0, seed_span[0]) : max(0, seed_span[1])] = True
    thresholds = _Thresholds(new, w, w_hat, l_min, zeta, metric, scale_quantile, wanted,
                             max_seeds > 1)
    # A dimension with no row that may seed gives no one-dimensional motif: its threshold is
    # only wanted if the AND below asks for it (most pairs find no motif at all).
    seeding = dims if wanted is None else dims[(wanted & ~new.flat[dims]).any(axis=1)]
    thresholds.prepare(seeding)
    thresholds.kernels(seeding)
    dim_motifs = []
    for k in seeding.tolist():
        found = thresholds.kernel(k)
        if found is None:
            continue
        d_rows, best_j, threshold = found
        if seed_span is not None:
            d_rows = d_rows.copy()
            d_rows[: max(0, seed_span[0])] = np.inf
            d_rows[max(0, seed_span[1]) :] = np.inf
        dm = _dim_motif(k, new.data[:, k], w.data[:, k], d_rows, best_j, new.flat[k], w.flat[k],
                        w_hat, threshold, l_min, l_max, shift, extension, max_seeds)
        if dm is not None:
            dim_motifs.append(dm)
    if combine == "intersect":
        groups = _intersect(dim_motifs, l_min, lag_tol)
    else:
        groups = _verify(dim_motifs, new, w, dims.tolist(), thresholds.get, w_hat)
    return [m for m in (_motif(g, new, w, n_sensors, l_min, shift, complete_motor)
                        for g in groups) if m]


class _Thresholds:
    """Each dimension's all-pairs extrema and threshold (lines 6-12) for one window pair.

    They are made when first asked for, or several at once by `kernels(dims)` (one batched
    kernel call, `motif_extrema_many`: the seeding dimensions of a pair are all computed).
    `kernel(k)` runs `motif_extrema_many` on dimension k alone (and ``d_x`` from the lattice when
    `scale_quantile` < 1) and returns its rows, their columns and the threshold of line 12, or
    None when no pair is allowed; `get(k)` the threshold alone. The kernel is exact, so when a
    dimension is computed, or whether it is at all, changes no number.
    """

    def __init__(self, new, w, w_hat, l_min, zeta, metric, scale_quantile, wanted, all_wanted):
        self.new, self.w, self.m, self.l_min = new, w, w_hat, l_min
        self.zeta, self.metric, self.q = zeta, metric, scale_quantile
        self.wanted, self.all_wanted = wanted, all_wanted
        self._done: dict[int, tuple | None] = {}
        self._scales: dict[int, float] = {}

    def prepare(self, dims: np.ndarray) -> None:
        """``d_x`` of these dimensions, in one pass."""
        todo = np.array([k for k in dims.tolist() if k not in self._scales], dtype=np.intp)
        if self.q < 1.0 and todo.size:
            got = window_quantiles(self.new, self.w, todo, self.m, self.q)
            self._scales.update(zip(todo.tolist(), got.tolist(), strict=True))

    def kernels(self, dims: np.ndarray) -> None:
        """`kernel` of these dimensions, their kernels run together (`motif_extrema_many`)."""
        todo = [k for k in dims.tolist() if k not in self._done]
        if not todo:
            return
        new, w = self.new, self.w
        found = motif_extrema_many(
            [(new.data[:, k], ~new.flat[k], _columns(w, k, self.m, self.l_min, self.q >= 1.0),
              new.sub_mean[k], new.sub_std[k]) for k in todo],
            start=new.start, wanted=self.wanted, all_wanted=self.all_wanted)
        for k, extrema in zip(todo, found, strict=True):
            self._done[k] = self._threshold(k, *extrema)

    def kernel(self, k: int) -> tuple | None:
        if k not in self._done:
            self.kernels(np.array([k]))
        return self._done[k]

    def get(self, k: int) -> float | None:
        found = self.kernel(k)
        return None if found is None else found[2]

    def _threshold(self, k: int, d_rows, best_j, d_min, d_max) -> tuple | None:
        if not np.isfinite(d_min):
            return None
        if self.q < 1.0:
            self.prepare(np.array([k]))
            d_max = max(self._scales[k], d_min)
        return d_rows, best_j, _threshold(d_min, d_max, self.zeta, self.metric)  # line 12


#: pairs per side of the lattice `pair_quantile` estimates a quantile on
QUANTILE_LATTICE = 64


def pair_quantile(a: np.ndarray, b: np.ndarray, m: int, q: float) -> float:
    """Return the ``q``-quantile of the mean point-wise distances of a's and b's m-long pairs.

    Estimated on the pairs of a fixed lattice: `QUANTILE_LATTICE` evenly spaced starts in each
    series (all of them when there are fewer), so the estimate is deterministic and costs
    ``64 * 64 * m`` operations whatever the windows' lengths.
    """
    ia = np.unique(np.linspace(0, a.size - m, QUANTILE_LATTICE).round().astype(np.intp))
    ib = np.unique(np.linspace(0, b.size - m, QUANTILE_LATTICE).round().astype(np.intp))
    steps = np.arange(m)
    sa = a[ia[:, None] + steps]  # (na, m)
    sb = b[ib[:, None] + steps]
    d = ((sa[:, None, :] - sb[None, :, :]) ** 2).mean(axis=2)
    return float(np.quantile(d, q))


def _columns(w: Window, k: int, m: int, l_min: int, want_max: bool) -> MotifColumns:
    """Dimension k of a window of W as the kernel's columns, made once and kept with `w`."""
    key = ("columns", k, m, l_min, want_max)
    if key not in w.tables:
        w.tables[key] = MotifColumns(w.data[:, k], ~w.flat[k], m, (-l_min, l_min),
                                     want_max=want_max, mean=w.sub_mean[k], std=w.sub_std[k],
                                     start=w.start)
    return w.tables[key]


def pair_quantiles(a: np.ndarray, b: np.ndarray, dims: np.ndarray, m: int,
                   q: float) -> np.ndarray:
    """Return `pair_quantile` of the columns `dims` of the windows `a` and `b`, all at once.

    The same numbers, to the bit (see `_lattice_quantiles`): of the lattice's pairs only those
    that can reach the quantile are computed.
    """
    return _lattice_quantiles(_Lattice(a, m), _Lattice(b, m), np.asarray(dims), q)


def window_quantiles(new: Window, w: Window, dims: np.ndarray, m: int, q: float) -> np.ndarray:
    """`pair_quantiles` of two windows, with each window's lattice made once and kept with it.

    ``w_new`` meets every window of W in one CMD call, and a window of W meets every later
    ``w_new``: their lattice subsequences and moments are cut once (in `Window.tables`).
    """
    return _lattice_quantiles(_window_lattice(new, m), _window_lattice(w, m), dims, q)


class _Lattice:
    """The lattice subsequences of `pair_quantile` of every column of `x`, and their moments.

    Attributes
    ----------
    subs : numpy.ndarray, shape (n, D, m)
        ``subs[p, k]`` is ``x[i_p : i_p + m, k]``, ``i_p`` the p-th lattice start.
    mean, std : numpy.ndarray, shape (n, D)
        Their means and (population) standard deviations.
    big : numpy.ndarray, shape (D,)
        The largest magnitude of each column on the lattice.
    """

    def __init__(self, x: np.ndarray, m: int) -> None:
        starts = np.unique(np.linspace(0, x.shape[0] - m, QUANTILE_LATTICE).round()
                           .astype(np.intp))
        self.subs = np.ascontiguousarray(x[starts[:, None] + np.arange(m)].transpose(0, 2, 1))
        self.mean = self.subs.mean(axis=2)
        self.std = self.subs.std(axis=2)
        self.big = np.abs(self.subs).max(axis=(0, 2))


def _window_lattice(w: Window, m: int) -> _Lattice:
    key = ("lattice", m)
    if key not in w.tables:
        w.tables[key] = _Lattice(w.data, m)
    return w.tables[key]


def _lattice_quantiles(la: _Lattice, lb: _Lattice, dims: np.ndarray, q: float) -> np.ndarray:
    """Return the q-quantile of each dimension's lattice-pair distances, computing few of them.

    Notes
    -----
    A pair's mean point-wise distance is ``(mu_a - mu_b)^2 + var(a - b)``, and
    ``(s_a - s_b)^2 <= var(a - b) <= (s_a + s_b)^2`` (Cauchy-Schwarz on the covariance), so the
    moments bound every pair from both sides; the bounds are widened by far more than their
    rounding (a relative 1e-9 and 1e-9 of the squared magnitude). np.quantile reads two order
    statistics, both among the ``top = n - floor(q (n - 1))`` largest distances (one more is
    kept against the rounding of ``q (n - 1)``). Let ``L`` be the top-th largest lower bound: at
    least ``top`` pairs lie at or above it, so a pair whose upper bound is below ``L`` lies below
    every one of those order statistics. Only the others are computed (about 5 % of the pairs on
    a session's stream), with the arithmetic of `pair_quantile` (the same bits), and the rest
    stand in as -1, below every distance: np.quantile then reads the same two values.
    """
    dims = np.asarray(dims, dtype=np.intp)
    na, nb, nd = la.subs.shape[0], lb.subs.shape[0], dims.size
    n = na * nb
    # (nd, na, nb): one dimension's pairs contiguous, for the partition below
    mu_a, s_a = la.mean[:, dims].T[:, :, None], la.std[:, dims].T[:, :, None]
    mu_b, s_b = lb.mean[:, dims].T[:, None, :], lb.std[:, dims].T[:, None, :]
    big = np.maximum(la.big[dims], lb.big[dims])
    slack = (1e-9 * big * big)[:, None, None]
    # gap = (mu_a - mu_b)^2, low = (gap + (s_a - s_b)^2) (1 - 1e-9) - slack and high likewise,
    # each step in place (the same operations as the expressions, without their temporaries)
    gap = np.subtract(mu_a, mu_b)
    np.multiply(gap, gap, out=gap)
    low, high = np.subtract(s_a, s_b), np.add(s_a, s_b)
    for bound, widen, sign in ((low, 1 - 1e-9, np.subtract), (high, 1 + 1e-9, np.add)):
        np.multiply(bound, bound, out=bound)
        np.add(gap, bound, out=bound)
        np.multiply(bound, widen, out=bound)
        sign(bound, slack, out=bound)
    low, high = low.reshape(nd, n), high.reshape(nd, n)
    top = min(n, n - int(np.floor(q * (n - 1))) + 1)
    low.partition(n - top, axis=1)  # in place: low is not read again
    floor = low[:, n - top]  # (nd,): the top-th largest bound
    k, p = np.nonzero(high >= floor[:, None])
    i, j = np.divmod(p, nb)
    dim = dims[k]
    diff = la.subs[i, dim] - lb.subs[j, dim]  # (pairs, m), as pair_quantile's last axis
    return _quantile_of_top((diff**2).mean(axis=1), p, k, n, nd, q)


def _quantile_of_top(values: np.ndarray, p: np.ndarray, k: np.ndarray, n: int, nd: int,
                     q: float) -> np.ndarray:
    """np.quantile(d, q, axis=0) of d (n, nd), ``d[p, k] = values`` and -1 elsewhere.

    The -1 stand-ins lie below both order statistics np.quantile reads (`_lattice_quantiles`),
    so these are found among `values` alone (sorted per column) instead of by partitioning all
    n entries of every column; they are then combined with np.quantile's own arithmetic for the
    linear method (numpy's ``_lerp``: the same bits, tested against np.quantile).
    """
    count = np.bincount(k, minlength=nd)
    first = np.concatenate(([0], np.cumsum(count)[:-1]))
    ordered = values[np.lexsort((values, k))]  # by column, then value
    h = (n - 1) * q  # numpy's virtual index of the linear method
    if h >= n - 1:  # the largest (np.quantile's index -1)
        lo_rank = hi_rank = n - 1
        gamma = 0.0
    else:
        lo_rank = math.floor(h)
        hi_rank, gamma = lo_rank + 1, h - lo_rank
    below = n - count  # stand-ins of each column, all below its order statistics
    if np.any(lo_rank < below):  # not so: the general way
        d = np.full((n, nd), -1.0)
        d[p, k] = values
        return np.quantile(d, q, axis=0)
    a = ordered[first + lo_rank - below]
    b = ordered[first + hi_rank - below]
    diff = b - a
    return b - diff * (1 - gamma) if gamma >= 0.5 else a + diff * gamma


def same_instance(a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether two stretches overlap by a quarter of the shorter or more (the same instance)."""
    return min(a[1], b[1]) - max(a[0], b[0]) >= SAME_STRETCH * min(a[1] - a[0], b[1] - b[0])


def _threshold(d_min: float, d_max: float, zeta: float, metric: str) -> float:
    """``zeta (d_x - d_n) + d_n`` (Algorithm 2, line 12), returned as a mean point-wise distance."""
    if metric == "squared":
        return zeta * (d_max - d_min) + d_min
    lo, hi = np.sqrt(d_min), np.sqrt(d_max)
    return float((zeta * (hi - lo) + lo) ** 2)


def _dim_motif(k, a, b, d_rows, best_j, flat_a, flat_b, m, threshold, l_min, l_max, shift,
               extension, max_seeds) -> DimMotif | None:
    """Try seeds of one dimension, best first, until one extends to L_min (lines 10-18)."""
    # one seed (the paper's): the first smallest, the stable sort's first
    order = [np.argmin(d_rows)] if max_seeds == 1 else np.argsort(d_rows, kind="stable")
    tried: list[tuple[int, int, int]] = []  # (i0, i1, lag) of the extensions tried
    for i in order:
        if len(tried) >= max_seeds or not np.isfinite(d_rows[i]):
            break
        i, j = int(i), int(best_j[i])
        if any(lo <= i < hi and lag == j - i for lo, hi, lag in tried):
            continue  # inside an extension already tried on the same diagonal
        found = extend_seed(a, b, i, j, m, threshold, l_max=l_max, shift=shift, rule=extension,
                            flat_a=flat_a, flat_b=flat_b)
        if found is None:
            tried.append((i, i + 1, j - i))
            continue
        tried.append((found[0], found[1], j - i))
        i0, i1, j0, j1 = _trim(found, flat_a, flat_b, m)
        if min(i0, j0) == 0 or i1 == a.shape[0] or j1 == b.shape[0]:
            continue  # cut by a window's edge: part of a pattern, not a whole one
        if i1 - i0 >= l_min:  # line 14
            diff = a[i0:i1] - b[j0:j1]
            return DimMotif(k, i0, i1, j0, j1, float(np.mean(diff * diff)))
    return None


def extend_seed(a, b, i, j, m, threshold, *, l_max, shift=None, rule="frontier", flat_a=None,
                flat_b=None):
    """Extend the seed pair ``a[i:i+m]``, ``b[j:j+m]`` (Algorithm 2, lines 12-13).

    Parameters
    ----------
    a, b : numpy.ndarray
        One dimension of ``w_new`` and of ``w``.
    i, j, m : int
        The seed pair and its length ŵ.
    threshold : float
        ``ζ (d_x - d_n) + d_n``.
    l_max : int
        Longest motif.
    shift : int, optional
        ``stream(a[0]) - stream(b[0])``: when given, the two instances are kept from overlapping
        in the stream.
    rule : {"frontier", "frontier_gap", "mean", "mean_flat"}
        What must stay below `threshold`: the mean distance of the ŵ-long subsequences at the
        growing end, or (the paper's words) the mean point-wise distance of the whole pair.
    flat_a, flat_b : numpy.ndarray of bool, optional
        Flat (trivial) ŵ-long subsequences of `a` and `b`. With ``"frontier"``,
        ``"frontier_gap"`` and ``"mean_flat"``, more than ŵ consecutive steps that are flat in
        both end the extension (silence cannot bridge two patterns).

    Returns
    -------
    (i0, i1, j0, j1) or None
        The extended pair ``a[i0:i1]``, ``b[j0:j1]``; None when the seed itself is not below the
        threshold.

    Notes
    -----
    One sample is added at a time, on the side whose distance is smaller; extension stops before
    the test would fail, at `l_max`, at an edge of either window or before the instances would
    overlap.
    """
    seed = a[i : i + m] - b[j : j + m]
    total = float(np.dot(seed, seed))
    if total / m >= threshold:
        return None
    gap = None if shift is None else abs(shift + i - j)  # stream distance of the two starts
    cap = l_max if gap is None else min(l_max, gap)
    # never look further than the longest motif could reach
    n_left = max(0, min(i, j, cap - m))
    n_right = max(0, min(a.shape[0] - (i + m), b.shape[0] - (j + m), cap - m))
    if rule in ("frontier", "frontier_gap"):
        sq = seed * seed
        flats = flat_a is not None and flat_b is not None
        nl, left = _frontier_steps(
            sq[::-1], a[i - n_left : i][::-1], b[j - n_left : j][::-1],
            flat_a[i - n_left : i][::-1] if flats else None,
            flat_b[j - n_left : j][::-1] if flats else None, m, threshold, rule)
        nr, right = _frontier_steps(
            sq, a[i + m : i + m + n_right], b[j + m : j + m + n_right],
            flat_a[i + 1 : i + 1 + n_right] if flats else None,
            flat_b[j + 1 : j + 1 + n_right] if flats else None, m, threshold, rule)
        if m + nl + nr <= cap:
            return i - nl, i + m + nr, j - nl, j + m + nr
        li, ri = _greedy(left[:nl].tolist(), right[:nr].tolist(), cap - m)
        return i - li, i + m + ri, j - li, j + m + ri
    # point-wise distances along the seed's diagonal, outwards from the seed on either side
    e_left = (a[i - n_left : i][::-1] - b[j - n_left : j][::-1]) ** 2
    e_right = (a[i + m : i + m + n_right] - b[j + m : j + m + n_right]) ** 2
    left_l, right_l = e_left.tolist(), e_right.tolist()
    if rule == "mean_flat" and flat_a is not None and flat_b is not None:
        # as with "frontier": silence matching silence may not bridge more than m samples
        steps_l = np.arange(1, n_left + 1)
        steps_r = np.arange(1, n_right + 1)
        stop_l = np.flatnonzero(_long_runs(flat_a[i - steps_l] & flat_b[j - steps_l], m))
        stop_r = np.flatnonzero(_long_runs(flat_a[i + steps_r] & flat_b[j + steps_r], m))
        n_left = int(stop_l[0]) if stop_l.size else n_left
        n_right = int(stop_r[0]) if stop_r.size else n_right
    length, li, ri = m, 0, 0
    while length < cap:
        take_left = li < n_left and (ri >= n_right or left_l[li] <= right_l[ri])
        if not take_left and ri >= n_right:
            break
        e = left_l[li] if take_left else right_l[ri]
        if (total + e) / (length + 1) >= threshold:
            break
        total += e
        length += 1
        if take_left:
            li += 1
        else:
            ri += 1
    return i - li, i + m + ri, j - li, j + m + ri


# Steps of an extension side computed at first: most extensions stop within a few dozen steps,
# and the rules are causal (a step's cost and stop depend on the steps before it only).
_FIRST_STEPS = 64


def _frontier_steps(sq, xa, xb, flat_x, flat_y, m, threshold, rule):
    """Return the steps a frontier rule takes on one side, and the costs computed so far.

    `sq` is the seed's point-wise distance in the side's order (outwards last), `xa` and `xb`
    the samples outwards from the seed in either window, `flat_x` and `flat_y` the flat flags of
    the subsequences each step starts (or None). The cost of step q is the mean of the m-long
    subsequence it completes; more than m consecutive steps flat in both are infinite (silence
    may not bridge two patterns). Costs are computed for the first `_FIRST_STEPS`, then four
    times as many, until the rule stops: the same numbers as over the whole side (cumulative
    sums and runs are prefixes of the whole side's).
    """
    n = xa.shape[0]
    k = min(n, _FIRST_STEPS)
    short = _steps_short(sq.tolist(), xa[:k].tolist(), xb[:k].tolist(),
                         None if flat_x is None else (flat_x[:k] & flat_y[:k]).tolist(),
                         m, threshold, rule == "frontier_gap", k == n)
    if short is not None:
        return short
    k = min(n, 4 * k)
    while True:
        e = (xa[:k] - xb[:k]) ** 2
        cost = _frontier(np.concatenate([sq, e]), m, k)
        if flat_x is not None:
            cost[_long_runs(flat_x[:k] & flat_y[:k], m)] = np.inf
        if rule == "frontier_gap":
            steps = _before_long_disagreement(cost, threshold, m, complete=k == n)
        else:
            above = np.flatnonzero(cost >= threshold)
            steps = int(above[0]) if above.size else (k if k == n else None)
        if steps is not None:
            return steps, cost
        k = min(n, 4 * k)


def _steps_short(sq, xa, xb, trivial, m, threshold, gap, complete):
    """Run `_frontier_steps` over a short prefix, step by step in Python floats.

    The same IEEE operations in the same order as the arrays' (the seed's and the steps'
    point-wise distances summed one after another, each cost a difference of two partial sums
    over m), without an array operation's overhead for the few dozen steps most extensions take.
    None when the prefix holds no stop and is not the whole side.
    """
    sums = [0.0]
    acc = 0.0
    for v in sq:
        acc += v
        sums.append(acc)
    costs: list[float] = []
    run_flat = run_above = 0
    last_below = -1
    for q in range(len(xa)):
        d = xa[q] - xb[q]
        acc += d * d
        sums.append(acc)
        cost = (sums[m + 1 + q] - sums[1 + q]) / m
        if trivial is not None:
            run_flat = run_flat + 1 if trivial[q] else 0
            if run_flat > m:
                cost = math.inf
        costs.append(cost)
        if cost >= threshold:
            if not gap:
                return q, np.array(costs)
            run_above += 1
            if run_above > m or cost == math.inf:
                return last_below + 1, np.array(costs)
        else:
            run_above, last_below = 0, q
    if not complete:
        return None
    return (last_below + 1 if gap else len(xa)), np.array(costs)


def _frontier(e: np.ndarray, m: int, n: int) -> np.ndarray:
    """Means of the m-long runs of `e` ending at m, m+1, ..., m+n-1 (the subsequences completed)."""
    csum = np.concatenate([[0.0], np.cumsum(e)])
    ends = np.arange(m + 1, m + n + 1)
    return (csum[ends] - csum[ends - m]) / m


def _long_runs(trivial: np.ndarray, m: int) -> np.ndarray:
    """Mask of the steps that extend a run of `trivial` steps beyond length m."""
    idx = np.arange(trivial.shape[0])
    last_false = np.maximum.accumulate(np.where(trivial, -1, idx))
    return (idx - last_false) > m


def _before_long_disagreement(x: np.ndarray, threshold: float, m: int, *,
                              complete: bool = True) -> int | None:
    """Return the steps to take: to the last below `threshold` before m + 1 in a row are not.

    A disagreement of at most m steps (one ŵ-long subsequence's worth) is passed through; an
    infinite cost (silence bridging too far) stops at once. With ``complete=False``, `x` is a
    prefix of the side's costs: None when it holds no stop yet.
    """
    above = x >= threshold
    stops = np.flatnonzero(_long_runs(above, m) | np.isinf(x))
    if not stops.size and not complete:
        return None
    n = int(stops[0]) if stops.size else int(x.shape[0])
    below = np.flatnonzero(~above[:n])
    return int(below[-1]) + 1 if below.size else 0


def _greedy(left: list, right: list, budget: int) -> tuple[int, int]:
    li = ri = 0
    while li + ri < budget and (li < len(left) or ri < len(right)):
        if ri >= len(right) or (li < len(left) and left[li] <= right[ri]):
            li += 1
        else:
            ri += 1
    return li, ri


def _trim(rng, flat_a, flat_b, m):
    """Drop the ends of a pair where both ŵ-long subsequences are flat."""
    i0, i1, j0, j1 = rng
    while i1 - i0 > m and flat_a[i0] and flat_b[j0]:
        i0 += 1
        j0 += 1
    while i1 - i0 > m and flat_a[i1 - m] and flat_b[j1 - m]:
        i1 -= 1
        j1 -= 1
    return i0, i1, j0, j1


def _kind(dims, n_sensors) -> str:
    sensors = any(d < n_sensors for d in dims)
    motors = any(d >= n_sensors for d in dims)
    if sensors and motors:
        return "sensorimotor"
    return "perceptual" if sensors else "motor"


def _intersect(dim_motifs, l_min, lag_tol) -> list[tuple[list[int], int, int, int]]:
    """AND by intersection: group motifs of overlapping ranges and agreeing alignments."""
    remaining = sorted(dim_motifs, key=lambda dm: (-dm.length, dm.dim))
    groups = []
    while remaining:
        anchor = remaining.pop(0)
        group = [anchor]
        lo, hi = anchor.i0, anchor.i1
        for dm in list(remaining):
            if abs(dm.lag - anchor.lag) > lag_tol:
                continue
            nlo, nhi = max(lo, dm.i0), min(hi, dm.i1)
            if nhi - nlo >= l_min:
                group.append(dm)
                lo, hi = nlo, nhi
                remaining.remove(dm)
        lag = int(np.median([dm.lag for dm in group]))
        groups.append(([dm.dim for dm in group], lo, hi, lag))
    return groups


def _verify(dim_motifs, new, w, dims, threshold_of, m) -> list[tuple[list[int], int, int, int]]:
    """AND by verification: each anchor's time frame gathers every dimension that agrees there.

    Anchors are taken longest first; an anchor whose frame overlaps an earlier frame by a quarter
    of its length or more is the same motif seen from another dimension and starts no new one.
    ``threshold_of(k)`` is dimension k's threshold (None when it has no allowed pair), asked for
    only when k moves in both windows over the frame.
    """
    anchors = sorted(dim_motifs, key=lambda dm: (-dm.length, dm.dim))
    groups: list[tuple[list[int], int, int, int]] = []
    for anchor in anchors:
        lo, hi, lag = anchor.i0, anchor.i1, anchor.lag
        if any(min(hi, g_hi) - max(lo, g_lo) >= 0.25 * (hi - lo) for _, g_lo, g_hi, _ in groups):
            continue
        members = [anchor.dim]
        for k in dims:
            if k != anchor.dim and _agrees(new, w, k, lo, hi, lag, m, threshold_of):
                members.append(k)
        groups.append((sorted(members), lo, hi, lag))
    return groups


def _agrees(new, w, k, lo, hi, lag, m, threshold_of) -> bool:
    """Dimension k over ``w_new[lo:hi]`` / ``w[lo+lag:hi+lag]``: non-trivial and similar.

    Each side must move (be non-flat) over at least a quarter of the frame: silence agreeing with
    silence is trivial, and so is a blip at the frame's edge. The mean point-wise distance over
    the frame must pass dimension k's own test (line 12).
    """
    if lo + lag < 0 or hi + lag > w.data.shape[0] or hi - lo < m:
        return False
    moving_new = 1.0 - new.flat[k, lo : hi - m + 1].mean()
    moving_w = 1.0 - w.flat[k, lo + lag : hi + lag - m + 1].mean()
    if min(moving_new, moving_w) < _MIN_MOVING:
        return False
    threshold = threshold_of(k)
    if threshold is None:
        return False
    diff = new.data[lo:hi, k] - w.data[lo + lag : hi + lag, k]
    return bool(np.mean(diff * diff) < threshold)


def _motif(group, new, w, n_sensors, l_min, shift, complete_motor=False) -> Motif | None:
    dims, lo, hi, lag = group
    # the common range, kept inside w and kept from overlapping itself in the stream
    lo = max(lo, -lag)
    hi = min(hi, w.data.shape[0] - lag)
    if hi - lo < l_min or abs(shift - lag) < hi - lo:
        return None
    kind = _kind(dims, n_sensors)
    put_back = []
    if kind == "sensorimotor":
        for k in range(n_sensors, new.data.shape[1]):
            if new.constant[k] and w.constant[k]:
                va, vb = new.data[0, k], w.data[0, k]
                if abs(va - vb) <= 1e-9 * (1.0 + abs(va)):
                    put_back.append(k)
            elif complete_motor and k not in dims and not (new.constant[k] or w.constant[k]):
                dims = [*dims, k]
    all_dims = sorted(list(dims) + put_back)
    return Motif(
        kind=kind,
        dims=tuple(all_dims),
        constant_dims=tuple(put_back),
        i0=lo,
        i1=hi,
        j0=lo + lag,
        j1=hi + lag,
        x=new.data[lo:hi, all_dims],
        y=w.data[lo + lag : hi + lag, all_dims],
    )


def motif_to_concept(motif: Motif, new: Window, w: Window, *, id: int, born: int) -> Concept:  # noqa: A002
    """Make a concept of a sensorimotor motif (Algorithm 2, lines 15-18 and 21)."""
    return Concept.from_pair(
        id,
        motif.x,
        motif.y,
        motif.dims,
        kind=motif.kind,
        occurrences=[
            (new.start + motif.i0, new.start + motif.i1),
            (w.start + motif.j0, w.start + motif.j1),
        ],
        born=born,
        constant_dims=motif.constant_dims,
    )
