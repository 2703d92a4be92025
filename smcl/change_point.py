"""Incremental change point discovery: the Robust Singular Spectrum Transform (RSST).

The paper's section "Incremental Change Point Discovery" (Eqs. 1-3) scores every sample of every
dimension by how far the dynamics just after it lie from the dynamics just before it, and
announces a change when the score aggregated over ``w_c`` samples exceeds ``T_c`` in ANY
dimension. This module holds

- `RSST`: the streaming transform over all dimensions at once, one vector in, the scores of the
  sample ``lag`` samples back out;
- `rsst`: the batch twin, giving the same numbers for a whole series;
- `ChangeDetector`: RSST + aggregation over ``w_c`` + threshold ``T_c`` in any dimension + a
  search for the peak + a refractory period, announcing `ChangePoint` events.

Two readings are built (``LearnerConfig.rsst_variant``): ``"paper"``, the paper's text taken
literally, and ``"smcl"`` (default), which detects level, frequency, amplitude and trend changes
with far fewer false alarms; ``docs/change_point.md`` gives the measurements behind the choice.
"""

from __future__ import annotations

import functools
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from smcl.config import LearnerConfig
from smcl.errors import MAX_ABS, InputError, check_matrix, check_vector

__all__ = ["RSST", "ChangeDetector", "ChangePoint", "rsst"]

#: samples x dimensions per chunk of the batch path (1024 samples of 10 dimensions: arrays of a
#: few MB; four chunks of a 3000-sample series, so that two threads stay busy)
_CHUNK_CELLS = 10240
#: fewest samples in a chunk; from twice this many there are at least two (two threads)
_MIN_CHUNK = 64
#: relative floor added to eigenvalues before taking logs (rank of noise-free, rank-deficient
#: windows is then found exactly; 1e-6 of the mean eigenvalue is far below any noise)
_LOG_FLOOR = 1e-6
#: the "smcl" structure weight is 0 when the weakest kept eigenvalue is at most 10x the mean
#: discarded one, 1 from 100x up (log-linear in between)
_SNR_LOW, _SNR_HIGH = 1.0, 2.0
#: share of the noise floor's energy added to the discarded eigenvalues (amplitude ~nu / 3)
_FLOOR_SHARE = 0.1
#: ``"smcl"``: a window whose lag-1 autocorrelation is below this is decomposed in two steps,
#: eigenvalues first (half the cost of `eigh`) and eigenvectors only once a score needs them.
#: Measured on planted changes of every kind: all the windows whose vectors no score needed
#: were below 0.5, and 0.7-4.4 % of those whose vectors were needed. It steers the time only.
_EAGER_RHO = 0.5
#: what `_stats` returns, and the part of it that `_shape` reads
_STAT_KEYS = ("mean", "std", "slope", "spread", "silent", "flat")
_SHAPE_STATS = ("mean", "flat", "silent")
#: `RSST.update` tests a sample of up to this many values in Python, a longer one with numpy
_FEW = 32
# ---------------------------------------------------------------------------------- kernels
def _geometry(config: LearnerConfig) -> tuple[int, int, int, int]:
    """Return ``(w, n, g, L)``: Hankel window, columns, gap and span ``L = w + n - 1``."""
    w, n, g = config.hankel_window, config.hankel_columns, config.hankel_gap
    return w, n, g, w + n - 1


def _kept_columns(config: LearnerConfig) -> int:
    """How many leading singular vectors a window keeps at most (``w // 2`` for "smcl")."""
    w = config.hankel_window
    return w if config.rsst_variant == "paper" else max(1, w // 2)


def _stats(win: np.ndarray, config: LearnerConfig) -> dict[str, np.ndarray]:
    """Cheap local statistics of windows ``(m, L)``: computed for every window.

    Returns ``mean``, ``std``, ``slope`` (least squares, per sample), ``spread`` (mean absolute
    successive difference without the two largest, so one level step inside the window does
    not count), ``silent`` (mean square <= ``silence_energy``) and ``flat`` (variance <= it).
    """
    span = win.shape[1]
    mean = win.sum(axis=1) * (1.0 / span)
    centred = win - mean[:, None]
    var = np.einsum("ij,ij->i", centred, centred) * (1.0 / span)
    u = np.arange(span) - (span - 1) / 2.0
    # successive differences over the flattened windows (one long loop, not one per window);
    # the last one of each row straddles two windows: made infinite, it sorts last
    flat = win.reshape(-1)
    steps = np.empty_like(flat)
    np.subtract(flat[1:], flat[:-1], out=steps[:-1])
    steps = np.abs(steps, out=steps).reshape(win.shape)
    steps[:, -1] = np.inf
    steps.sort(axis=1)
    keep = max(1, span - 3)
    return {
        # einsum, not BLAS: BLAS sums a row differently by its position in the batch, which
        # would make the scores depend, by rounding, on how the series is chunked
        "mean": mean, "std": np.sqrt(var), "slope": np.einsum("ij,j->i", centred, u / (u @ u)),
        "spread": steps[:, :keep].sum(axis=1) * (1.0 / keep),
        "silent": np.einsum("ij,ij->i", win, win) * (1.0 / span) <= config.silence_energy,
        "flat": var <= config.silence_energy,
    }


def _shape(win: np.ndarray, stats: dict, config: LearnerConfig) -> dict[str, np.ndarray]:
    """Hankel subspaces of windows ``(m, L)``: leading singular vectors, kept rank, structure.

    Returns
    -------
    dict of numpy.ndarray
        ``vec`` (m, w, k): the ``k`` strongest left singular vectors of the window's Hankel
        matrix, strongest first (zeros for a window without directions); ``rank`` (m,): how
        many are kept, ``l``; ``struct`` (m,): how far the kept subspace stands above the noise,
        in [0, 1] (``"smcl"``; 1 for ``"paper"``); ``todo`` (m,): windows whose ``vec`` is
        not computed yet (`_decompose` does it from their lag-covariance ``cov`` (m, w, w)).

    Notes
    -----
    The Hankel matrix of a window has columns ``win[j:j + w]``, ``j = 0 .. n-1``: with
    ``win = x[t-L : t]`` it is ``B(t)`` of Eq. 1, with ``win = x[t+g : t+g+L]`` it is ``A(t)``
    of Eq. 2 (our ``g = 0`` starts the future at ``t``; Eq. 2 as printed is ``g = 1``). Its left
    singular vectors are the eigenvectors of the lag-covariance ``H H^T`` (w x w), its squared
    singular values the eigenvalues ``lambda``: one stacked `numpy.linalg.eigh` for all windows
    that are not flat, except that in ``"smcl"`` noise-like windows (lag-1 autocorrelation
    below 0.5) get their eigenvalues only (`numpy.linalg.eigvalsh`, half the cost) and their
    eigenvectors later, if a score needs them (`_shape_score`): most never do.

    ``"paper"``: the raw window; ``l`` at the largest gap between consecutive eigenvalues (the
    paper: "largest-gap in Eigen values"); a flat window spans the constant vector, a silent one
    nothing. ``"smcl"``: the window minus its mean, so the subspace describes the shape of the
    dynamics and the level is left to the level statistic; ``l`` at the largest gap between
    consecutive log-eigenvalues, at most ``k = w // 2`` (the plain gap nearly always stops
    after the first direction, and noise has its largest log-gap at the bottom of the
    spectrum); flat and silent windows have no shape and span nothing. The structure weight is
    0 when ``lambda_l`` is at most 10 times the mean discarded eigenvalue (plus a tenth of
    the noise floor's ``nu^2 n``) and 1 from 100 times up, log-linear in between.
    """
    m = win.shape[0]
    w = config.hankel_window
    k = _kept_columns(config)
    paper = config.rsst_variant == "paper"
    flat, silent = stats["flat"], stats["silent"]
    vec = np.zeros((m, w, k))
    rank = np.zeros(m, dtype=np.intp)
    struct = np.zeros(m)
    todo = np.zeros(m, dtype=bool)
    cov = np.zeros((m, w, w))  # read only where todo; zeros elsewhere keep the state reproducible
    if paper:
        lone = flat & ~silent
        vec[lone, :, 0] = 1.0 / np.sqrt(w)
        rank[lone] = 1
        struct[:] = 1.0
    active = np.flatnonzero(~flat)
    if active.size:
        sub = win[active]
        if not paper:
            sub = sub - stats["mean"][active, None]
        span = win.shape[1]
        cols = sub[:, _hankel_index(span, w)]  # (ma, n, w): the columns of H
        lagcov = np.matmul(cols.transpose(0, 2, 1), cols)  # H H^T
        if paper:
            lazy = np.zeros(len(active), dtype=bool)
        else:  # noise-like windows (little lag-1 correlation) rarely need their vectors
            lazy = (np.einsum("ij,ij->i", sub[:, 1:], sub[:, :-1])
                    < _EAGER_RHO * np.einsum("ij,ij->i", sub, sub))
        lam = np.empty((len(active), w))  # ascending
        now, later = np.flatnonzero(~lazy), np.flatnonzero(lazy)
        if now.size:
            lam[now], eig = np.linalg.eigh(lagcov[now])
            vec[active[now]] = _leading(eig, k)
        if later.size:
            lam[later] = np.linalg.eigvalsh(lagcov[later])
            todo[active[later]] = True
            cov[active[later]] = lagcov[later]
        lam = np.maximum(lam[:, ::-1], 0.0)
        if paper:
            keep = np.argmax(lam[:, :-1] - lam[:, 1:], axis=1) + 1
        else:
            mean_lam = lam.sum(axis=1) * (1.0 / w)
            logs = np.log(lam[:, : k + 1] + (_LOG_FLOOR * mean_lam + 1e-300)[:, None])
            keep = np.argmax(logs[:, :-1] - logs[:, 1:], axis=1) + 1
            at = np.arange(len(keep))
            weakest = lam[at, keep - 1]
            tail = np.cumsum(lam[:, ::-1], axis=1)[:, ::-1]  # tail[:, j] = sum of lam[j:]
            # discarded energy per direction plus a tenth of the noise floor's (nu^2 per
            # sample, n samples per direction): structure far below the floor is noise
            floor_energy = _FLOOR_SHARE * config.noise_floor**2 * config.hankel_columns
            rest = tail[at, keep] / (w - keep) + floor_energy
            ratio = weakest / np.maximum(rest, 1e-12 * mean_lam + 1e-300)
            struct[active] = np.clip(
                (np.log10(np.maximum(ratio, 1e-300)) - _SNR_LOW) / (_SNR_HIGH - _SNR_LOW), 0, 1
            )
        rank[active] = keep
    return {"vec": vec, "rank": rank, "struct": struct, "todo": todo, "cov": cov}


def _leading(eig: np.ndarray, k: int) -> np.ndarray:
    """Return the ``k`` last columns of ascending eigenvectors ``(m, w, w)``, strongest first."""
    w = eig.shape[-1]
    return eig[:, :, : w - k - 1 : -1] if k < w else eig[:, :, ::-1]


def _decompose(lent: dict, rows: np.ndarray) -> None:
    """Fill in the eigenvectors of the windows among `rows` still waiting for them."""
    rows = np.unique(rows[lent["todo"][rows]])
    if rows.size:
        _, eig = np.linalg.eigh(lent["cov"][rows])
        lent["vec"][rows] = _leading(eig, lent["vec"].shape[-1])
        lent["todo"][rows] = False


@functools.lru_cache(maxsize=8)
def _hankel_index(span: int, w: int) -> np.ndarray:
    """``idx[j, i] = i + j``: ``win[:, idx]`` are the ``n = span - w + 1`` Hankel columns."""
    return np.arange(span - w + 1)[:, None] + np.arange(w)[None, :]


def _outside_both(vec_b: np.ndarray, lb: np.ndarray, vec_a: np.ndarray, la: np.ndarray,
                  paper: bool) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 3, ``mean_i (1 - cos theta_i)``, for the future against the past and back.

    Rows are pairs of a past (B) and a future (A) window that both span something (``lb``,
    ``la`` >= 1). ``cos theta_i`` is the norm of the projection of a kept direction onto the
    span of the other window's first ``r`` directions: ``r = l_B`` for the future against the
    past in the paper's reading; ``r`` equal to the rank of the side being projected in ours
    (equal ranks).
    """
    proj = np.matmul(vec_b.transpose(0, 2, 1), vec_a)  # U_B^T U_A, (m, k, k): [past j, future i]
    sq = proj * proj
    at = np.arange(len(la))
    cols = np.arange(sq.shape[-1])
    # running sums over the reference directions: cs[:, r - 1] is the squared projection onto
    # the first r of them (the same additions, in the same order, as a masked sum)
    cos_a = np.sqrt(np.minimum(np.cumsum(sq, axis=1)[at, (lb if paper else la) - 1], 1.0))
    d_a = ((1.0 - cos_a) * (cols < la[:, None])).sum(axis=1) / la
    if paper:
        return d_a, d_a
    cos_b = np.sqrt(np.minimum(np.cumsum(sq, axis=2)[at, :, lb - 1], 1.0))
    d_b = ((1.0 - cos_b) * (cols < lb[:, None])).sum(axis=1) / lb
    return d_a, d_b


def _shape_score(lent: dict, rows_b: np.ndarray, rows_a: np.ndarray, config: LearnerConfig,
                 floor: np.ndarray | None = None) -> np.ndarray:
    """Return the subspace piece of the score of window pairs.

    Pair ``i`` is the past window ``rows_b[i]`` and the future window ``rows_a[i]`` of the
    analyses `lent` (``vec``, ``rank``, ``struct``, ``todo``, ``cov`` as from `_shape`).

    ``"smcl"``: ``max(d(A|B), d(B|A))`` times the larger structure weight, 0 when either
    window spans nothing. ``"paper"``: ``d(A|B)`` against the span of the ``l_B`` past
    directions, 1 when either window spans nothing (a sensor waking up or falling silent).
    Only pairs whose value is not fixed by those rules are projected, and only their
    subspaces are gathered (a silent or noise-only dimension costs next to nothing).

    ``floor`` (``"smcl"``): for each pair, a value the score of its samples reaches anyway (the
    smallest of their level and spread pieces). The piece is at most the structure weight, so
    where the weight does not exceed the floor it cannot change a score: it is left at 0, and
    those windows need no eigenvectors.
    """
    paper = config.rsst_variant == "paper"
    lb, la = lent["rank"][rows_b], lent["rank"][rows_a]
    live = (lb > 0) & (la > 0)
    if paper:
        out = np.ones(len(rows_b))
    else:
        weight = np.maximum(lent["struct"][rows_b], lent["struct"][rows_a])
        live &= weight > (0.0 if floor is None else floor)
        out = np.zeros(len(rows_b))
    at = np.flatnonzero(live)
    if at.size:
        _decompose(lent, np.concatenate([rows_b[at], rows_a[at]]))
        d_a, d_b = _outside_both(lent["vec"][rows_b[at]], lb[at],
                                 lent["vec"][rows_a[at]], la[at], paper)
        out[at] = d_a if paper else np.maximum(d_a, d_b) * weight[at]
    return out


def _squash(z: np.ndarray, power: float) -> np.ndarray:
    zp = np.minimum(z, 1e100) ** power  # capped: an unbounded z (no noise floor) maps to 1
    return zp / (1.0 + zp)


def _evidence(past: dict, future: dict, config: LearnerConfig) -> np.ndarray | None:
    """Return the larger of the level and spread pieces of the ``"smcl"`` score (None: paper)."""
    if config.rsst_variant == "paper":
        return None
    nu = config.noise_floor
    between = config.hankel_window + config.hankel_columns - 1 + config.hankel_gap
    diff = future["mean"] - past["mean"]
    detrended = diff - between * 0.5 * (past["slope"] + future["slope"])
    tiny = 1e-300 if nu == 0 else 0.0
    level = np.minimum(np.abs(diff), np.abs(detrended)) / (future["std"] + past["std"] + nu + tiny)
    spread = np.abs(np.log((future["spread"] + nu + tiny) / (past["spread"] + nu + tiny)))
    p = config.robust_power
    return np.maximum(_squash(level / config.level_scale, p),
                      _squash(spread / config.spread_scale, p))


def _score(past: dict, future: dict, shape: np.ndarray, other: np.ndarray | None,
           config: LearnerConfig) -> np.ndarray:
    """Change scores of samples from the statistics of their past (B) and future (A) windows.

    ``shape`` is `_shape_score` of the same samples, ``other`` their `_evidence`.

    Returns the ``"smcl"`` score (in [0, 1]) or the ``"paper"`` score before its running-max
    normalisation.

    Notes
    -----
    ``"paper"``: Eq. 3 averaged over the ``l_A`` kept future directions against the span of the
    ``l_B`` kept past ones (a silent past spans nothing, so a sensor waking up scores 1, and a
    live past falling silent scores 1 too; two silent windows score 0), times
    ``|mu_A - mu_B|**p`` (the robust weighting).

    ``"smcl"``: the maximum of three pieces of evidence, each in [0, 1]:

    - *shape*: Eq. 3 both ways, ``max(d(A|B), d(B|A))``, where ``d(A|B)`` averages
      ``1 - cos theta`` of the ``l_A`` kept future directions against the top ``l_A`` past
      directions (equal ranks, so a past with a larger noise rank cannot swallow the future),
      times the larger of the two windows' structure weights (two noise windows have random
      subspaces that differ by chance); 0 when either window is flat or silent (it has no
      shape: a sensor waking up is a level or spread change, and an angle of 90 degrees to
      an empty subspace would hold for all ``L`` samples before the onset, not peak at it);
    - *level*: ``|delta| / (s_A + s_B + nu)`` through ``squash``, where ``delta`` is the smaller
      of the mean difference and the mean difference less what the windows' common slope
      explains (a steady trend is not a change);
    - *spread*: ``|log((v_A + nu) / (v_B + nu))|`` through ``squash``, ``v`` the robust mean
      absolute successive difference (it moves with amplitude and with frequency).

    Two silent windows score 0.
    """
    both_silent = past["silent"] & future["silent"]
    if config.rsst_variant == "paper":
        raw = shape.copy()
        raw[both_silent] = 0.0
        return raw * np.abs(future["mean"] - past["mean"]) ** config.robust_power
    score = np.maximum(shape, other)
    score[both_silent] = 0.0
    return score


# ---------------------------------------------------------------------------------- streaming
class RSST:
    """Streaming Robust Singular Spectrum Transform over every dimension at once.

    Parameters
    ----------
    config : LearnerConfig, optional
        Uses ``hankel_window`` (w), ``hankel_columns`` (n), ``hankel_gap`` (g),
        ``rsst_variant``, ``robust_power``, ``noise_floor``, ``level_scale``, ``spread_scale``,
        ``shape_stride``, ``stream_block``, ``score_decay`` (``"paper"``) and
        ``silence_energy``.
    n_dims : int, optional
        Width of the stream; defaults to ``config.n_dims``.

    Attributes
    ----------
    lag : int
        ``g + w + n - 2 + (stream_block - 1)``, 53 by default: the scores of sample ``t``
        are returned by the update that receives sample ``t + lag``. The future Hankel matrix
        of ``t`` ends ``g + w + n - 2`` samples after it; samples are then analysed in blocks
        of ``stream_block`` (one stacked computation per block instead of one per sample).
    n_seen : int
        Samples received so far.

    Notes
    -----
    Every window of ``L = w + n - 1`` samples is analysed once: the window that starts at
    ``t + g`` is the future ``A`` (Eq. 2) of sample ``t``, the one that starts at ``t - L`` its
    past ``B`` (Eq. 1). Window statistics wait in a ring of ``g + L + stream_block +
    shape_stride`` slots, subspaces in a ring of ``(g + L + stream_block) // shape_stride + 3``
    lenders, scores in a ring of ``lag + 1``: memory and time per sample are constant. Windows
    that are silent or flat skip the eigen-decomposition; with ``shape_stride > 1`` so do all
    windows but every ``shape_stride``-th, which lend their subspace to the next ones; the
    eigenvectors of a noise-like lender wait until a score needs them (`_shape`).
    """

    def __init__(self, config: LearnerConfig | None = None, *, n_dims: int | None = None):
        self.config = config if config is not None else LearnerConfig()
        self.n_dims = int(n_dims) if n_dims is not None else self.config.n_dims
        if self.n_dims < 1:
            raise InputError(f"n_dims must be at least 1, got {n_dims}")
        _, _, g, span = _geometry(self.config)
        self._span, self._g = span, g
        self._stride = self.config.shape_stride
        self._block = self.config.stream_block
        self.lag = g + span - 1 + self._block - 1
        d = self.n_dims
        self._keep = span + self._block - 1  # samples that the windows of one block cover
        self._buf = np.zeros((d, 2 * self._keep))  # doubled ring: contiguous views
        # window statistics, by window; subspaces, by lender (window k lends to k+1 .. k+stride-1
        # when k % stride == 0): enough slots for every window a block still reads
        self._ring_len = g + span + self._block + self._stride
        self._lend_len = (g + span + self._block) // self._stride + 3
        zero = np.zeros((1, span))
        stats = _stats(zero, self.config)
        shape = _shape(zero, stats, self.config)
        self._ring = {
            k: np.zeros((self._ring_len, d) + v.shape[1:], dtype=v.dtype) for k, v in stats.items()
        }
        self._lent = {
            k: np.zeros((self._lend_len, d) + v.shape[1:], dtype=v.dtype) for k, v in shape.items()
        }
        self._out = np.zeros((self.lag + 1, d))
        self._runmax = np.zeros(d)
        self._scored_to = 0  # one past the newest sample scored
        self.n_seen = 0

    def update(self, x) -> np.ndarray | None:
        """Take one sample; return the scores of sample ``t = s - lag``.

        Parameters
        ----------
        x : array_like
            One vector of ``n_dims`` finite numbers; its index ``s`` is ``n_seen`` before the
            call.

        Returns
        -------
        numpy.ndarray or None
            ``(n_dims,)`` change scores in [0, 1] of sample ``s - lag``, or None while that
            sample has no full past Hankel matrix (``s - lag < w + n - 1``).

        Raises
        ------
        InputError
            `x` is not a finite numeric vector of length ``n_dims``, or has a value above
            1e100 in magnitude (its square would overflow); nothing changes.
        """
        # every value within MAX_ABS (NaN fails the comparison too); a few values as Python
        # floats (`_FEW`: 3.7 us against 7.5 us for numpy's abs and max of ten)
        if not (type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (self.n_dims,)
                and x.size and (all(-MAX_ABS <= v <= MAX_ABS for v in x.tolist())
                                if x.size <= _FEW else np.abs(x).max() <= MAX_ABS)):
            x = check_vector(x, self.n_dims)  # the general case, and the error that says why
        s, keep = self.n_seen, self._keep
        self._buf[:, s % keep] = x
        self._buf[:, s % keep + keep] = x
        self.n_seen = s + 1
        if (s + 1) % self._block == 0:
            self._process_block(s)
        t = s - self.lag
        if t < self._span:
            return None
        return self._out[t % len(self._out)].copy()

    def _scored(self, t: int) -> np.ndarray:
        """Return the scores of samples ``t`` .. the newest scored, as `update` will return them."""
        return self._out[np.arange(t, self._scored_to) % len(self._out)]

    def _process_block(self, s: int) -> None:
        """Analyse the windows that ended in the block closing at sample `s`; score them."""
        span, g, config, ring, R = self._span, self._g, self.config, self._ring, self._ring_len
        k_hi = s - span + 1  # the newest window covers x[k_hi : s + 1]
        k_lo = max(0, k_hi - self._block + 1)
        if k_hi < 0:
            return
        first = k_lo % self._keep  # x[k_lo] sits there in the doubled ring
        chunk = self._buf[:, first : first + (s - k_lo + 1)]
        wins = np.ascontiguousarray(sliding_window_view(chunk, span, axis=1).transpose(1, 0, 2))
        K, d = wins.shape[0], self.n_dims
        ks = np.arange(k_lo, k_hi + 1)
        ana = {k: v.reshape(K, d) for k, v in _stats(wins.reshape(K * d, span), config).items()}
        slots = ks % R
        for k, v in ana.items():
            ring[k][slots] = v
        lend = ks % self._stride == 0
        if lend.any():
            own = wins[lend].reshape(-1, span)
            computed = _shape(own, {k: ana[k][lend].reshape(-1) for k in _SHAPE_STATS}, config)
            at = (ks[lend] // self._stride) % self._lend_len
            for k, v in computed.items():
                self._lent[k][at] = v.reshape((-1, d) + v.shape[1:])
        ts = ks - g
        ok = ts >= span
        if not ok.any():
            return
        ts = ts[ok]
        m = len(ts)
        past = {k: ring[k][(ts - span) % R].reshape(m * d) for k in _STAT_KEYS}
        future = {k: ring[k][slots[ok]].reshape(m * d) for k in _STAT_KEYS}
        Q = self._lend_len
        lent = {k: v.reshape((Q * d,) + v.shape[2:]) for k, v in self._lent.items()}  # views
        dims = np.arange(d)
        rows_b = ((((ts - span) // self._stride) % Q)[:, None] * d + dims).ravel()
        rows_a = ((((ts + g) // self._stride) % Q)[:, None] * d + dims).ravel()
        other = _evidence(past, future, config)
        shape = _shape_score(lent, rows_b, rows_a, config, floor=other)
        score = _score(past, future, shape, other, config).reshape(m, d)
        if config.rsst_variant == "paper":
            for i in range(m):
                self._runmax = np.maximum(score[i], config.score_decay * self._runmax)
                score[i] = np.divide(score[i], self._runmax, out=np.zeros(d),
                                     where=self._runmax > 0)
        self._out[ts % len(self._out)] = np.clip(score, 0.0, 1.0)
        self._scored_to = int(ts[-1]) + 1


# ---------------------------------------------------------------------------------- batch
def rsst(X, config: LearnerConfig | None = None, *, workers: int = 2) -> np.ndarray:
    """Batch RSST: the change scores of every sample of every dimension.

    Parameters
    ----------
    X : array_like
        ``(T, d)`` time series (a 1-D array is one dimension).
    config : LearnerConfig, optional
        As for `RSST`.
    workers : int, optional
        Threads that score the chunks of the series (default 2, at most the CPUs this process
        may use; 1 runs serially). The result does not depend on it, bit for bit: the chunks
        are the same and each is computed the same way whichever thread takes it.

    Returns
    -------
    numpy.ndarray
        ``(T, d)`` scores in [0, 1], equal to what `RSST.update` returns for each sample.
        Samples without a full past or future Hankel matrix (the first ``w + n - 1`` and the
        last ``lag``) score 0.

    Raises
    ------
    InputError
        `X` is not a finite numeric 1-D or 2-D array, or `workers` is below 1.

    Notes
    -----
    Eqs. 1-3 of the paper for all samples at once: the lagged windows are strided views, their
    lag-covariances one stacked matrix product and their eigen-decompositions one stacked
    `numpy.linalg.eigh` per chunk, over the windows that are neither silent nor flat (and, with
    ``shape_stride > 1``, only every ``shape_stride``-th window). numpy releases the GIL in
    ``eigh`` and in its array loops, so two threads on two cores take about half the time
    (``docs/change_point.md`` gives the CPU time it costs).
    """
    config = config if config is not None else LearnerConfig()
    if int(workers) < 1:
        raise InputError(f"workers must be at least 1, got {workers}")
    arr = np.asarray(X)
    X = check_matrix(arr, arr.shape[1] if arr.ndim == 2 else 1)
    T, d = X.shape
    _, _, g, span = _geometry(config)
    out = np.zeros((T, d))
    first, last = span, T - g - span  # scorable samples t in [first, last]
    if last < first:
        return out
    Xt = np.ascontiguousarray(X.T)
    bounds = _chunk_bounds(first, last + 1, d)

    def score(i: int) -> None:
        t0, t1 = bounds[i], bounds[i + 1]
        out[t0:t1] = _rsst_chunk(Xt, t0, t1, config)

    workers = min(int(workers), len(bounds) - 1, _usable_cpus())
    if workers > 1:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(score, range(len(bounds) - 1)))
    else:
        for i in range(len(bounds) - 1):
            score(i)
    if config.rsst_variant == "paper":
        runmax = np.zeros(d)
        decay = config.score_decay
        for t in range(first, last + 1):
            runmax = np.maximum(out[t], decay * runmax)
            out[t] = np.divide(out[t], runmax, out=np.zeros(d), where=runmax > 0)
    return np.clip(out, 0.0, 1.0)


def _usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on Linux
        return os.cpu_count() or 1


def _chunk_bounds(lo: int, hi: int, d: int) -> list[int]:
    """Return the bounds of the chunks of samples ``lo .. hi-1`` of a ``d``-dimensional series.

    Chunks hold at most ``_CHUNK_CELLS // d`` samples (at least `_MIN_CHUNK`), and there is an
    even number of them from ``2 * _MIN_CHUNK`` samples on (two threads then share the work
    evenly). The split depends on the series' shape only, never on the number of threads, so
    that a threaded run computes exactly the chunks of a serial one.
    """
    n = hi - lo
    parts = -(-n // max(_MIN_CHUNK, _CHUNK_CELLS // d))
    if parts % 2 and n >= 2 * _MIN_CHUNK:
        parts += 1
    return [lo + (n * i) // parts for i in range(parts + 1)]


def _rsst_chunk(Xt: np.ndarray, t0: int, t1: int, config: LearnerConfig) -> np.ndarray:
    """Return the scores ``(t1 - t0, d)`` of samples ``t0 .. t1-1`` of ``Xt`` ``(d, T)``.

    ``"paper"`` scores come before their running-maximum normalisation (a serial pass).

    The samples' past windows start at ``t - L``, their futures at ``t + g``; window ``k``
    covers ``x[k : k + L]`` and takes its subspace from window ``k - k % shape_stride`` (its
    lender). Every window is analysed once; the subspace piece of the score depends on the two
    lenders only, so it is computed once per distinct pair (half as often as there are samples
    at stride 4).
    """
    d = Xt.shape[0]
    _, _, g, span = _geometry(config)
    stride = config.shape_stride
    k0, k1 = t0 - span, t1 + g
    c0 = k0 - k0 % stride  # the first lender
    views = sliding_window_view(Xt[:, c0 : k1 - 1 + span], span, axis=1)  # (d, K, span)
    wins = np.ascontiguousarray(views.transpose(1, 0, 2))  # (K, d, span): windows c0 .. k1-1
    n_win = k1 - c0
    ana = {k: v.reshape(n_win, d) for k, v in _stats(wins.reshape(-1, span), config).items()}
    lent = _shape(wins[::stride].reshape(-1, span),
                  {k: ana[k][::stride].reshape(-1) for k in _SHAPE_STATS}, config)
    m = t1 - t0
    p0, f0 = t0 - span - c0, t0 + g - c0  # window offsets from c0 of the first past, future
    past = {k: ana[k][p0 : p0 + m].reshape(m * d) for k in _STAT_KEYS}  # views, not copies
    future = {k: ana[k][f0 : f0 + m].reshape(m * d) for k in _STAT_KEYS}
    other = _evidence(past, future, config)
    # one subspace comparison per distinct (past lender, future lender): both rise with t
    lp, lf = (np.arange(m) + p0) // stride, (np.arange(m) + f0) // stride
    new = np.ones(m, dtype=bool)
    new[1:] = (lp[1:] != lp[:-1]) | (lf[1:] != lf[:-1])
    starts = np.flatnonzero(new)
    floor = None if other is None else (
        np.minimum.reduceat(other.reshape(m, d), starts, axis=0).ravel())
    dims = np.arange(d)
    shape = _shape_score(lent, (lp[starts, None] * d + dims).ravel(),
                         (lf[starts, None] * d + dims).ravel(), config, floor)
    shape = shape.reshape(len(starts), d)[np.cumsum(new) - 1].ravel()
    return _score(past, future, shape, other, config).reshape(m, d)


# ---------------------------------------------------------------------------------- announcer
@dataclass(frozen=True)
class ChangePoint:
    """A change announced by `ChangeDetector`.

    Attributes
    ----------
    t : int
        Sample index in the stream of the change: the centre of the aggregation window at the
        peak of the aggregated score.
    dims : tuple of int
        Dimensions whose aggregated score exceeded ``T_c`` while the peak was searched.
    score : float
        The largest aggregated score.
    """

    t: int
    dims: tuple[int, ...]
    score: float


class ChangeDetector:
    """RSST + aggregation over ``w_c`` + threshold ``T_c`` in ANY dimension + refractory.

    Parameters
    ----------
    config : LearnerConfig, optional
        Adds ``change_window`` (w_c), ``change_threshold`` (T_c), ``peak_window`` and
        ``refractory`` to the RSST parameters.
    n_dims : int, optional
        Width of the stream; defaults to ``config.n_dims``.

    Attributes
    ----------
    lag : int
        Upper bound on ``s - t`` when the update receiving sample ``s`` announces a change at
        ``t``: ``RSST.lag + 2 * peak_window - 1 + (w_c - 1) // 2``.
    last_scores : numpy.ndarray or None
        Per-dimension RSST scores of the most recently scored sample.
    last_aggregate : numpy.ndarray or None
        Per-dimension mean of the last ``w_c`` scores, up to and including that sample.
    last_scored_t : int or None
        Index of that sample.

    Notes
    -----
    The paper: "we aggregate RSST's output with a small window of size w_c and once this value
    exceeds a pre-defined threshold T_c a change is announced ... if the threshold is exceeded
    in ANY dimension". We aggregate by the trailing mean. Once the aggregate first exceeds
    ``T_c`` in an *armed* dimension, we follow it until it has not risen for ``peak_window``
    samples (at most ``2 * peak_window`` samples) and announce the change at its peak, naming
    every armed dimension that exceeded ``T_c`` meanwhile. Those dimensions are then disarmed
    until ``refractory`` samples after the change have passed *and* their aggregate has fallen
    below ``T_c`` (so one long excursion is one change), while the other dimensions stay armed.
    """

    def __init__(self, config: LearnerConfig | None = None, *, n_dims: int | None = None):
        self.config = config if config is not None else LearnerConfig()
        self.rsst = RSST(self.config, n_dims=n_dims)
        self.n_dims = self.rsst.n_dims
        c = self.config
        self._shift = (c.change_window - 1) // 2
        self.lag = self.rsst.lag + 2 * c.peak_window - 1 + self._shift
        self._n_scored = 0
        self._tail = np.zeros((0, self.n_dims))  # the last w_c - 1 scores (fewer at first)
        # the aggregates of the samples RSST has scored and `update` not yet returned
        self._first, self._agg, self._agg_rows = 0, np.zeros((0, self.n_dims)), []
        self._agg_list: list[list[float]] = []
        self._above: list[list[bool]] = []
        self._any_above: list[bool] = []
        self.last_scores: np.ndarray | None = None
        self.last_aggregate: np.ndarray | None = None
        self.last_scored_t: int | None = None
        self._search: dict | None = None
        self._quiet_until = [-1] * self.n_dims  # per dim: no trigger at times <= this
        self._armed = [True] * self.n_dims
        self._disarmed: list[int] = []

    def update(self, x) -> ChangePoint | None:
        """Take one sample; return a `ChangePoint` when one is announced.

        Raises
        ------
        InputError
            `x` is not a finite numeric vector of length ``n_dims``; nothing changes.
        """
        scores = self.rsst.update(x)
        if scores is None:
            return None
        return self._step(scores, self.rsst.n_seen - 1 - self.rsst.lag)

    def _aggregate(self, t: int) -> None:
        """Aggregate the scores RSST holds from sample `t` on, for the updates that return them.

        RSST scores a block of samples at once; their trailing means over ``w_c`` are computed
        together here, ``agg[b] = sum(ring) / w_c`` with the sum taken over the ring of the last
        ``w_c`` scores in the order of its slots (score ``q`` sits in slot ``q % w_c``), as
        ``np.add.reduce(ring, axis=0)`` takes it: the same numbers as one reduction per sample
        (tested against a per-sample twin). So are their comparisons with ``T_c``, as lists
        for `_step`'s per-sample logic in Python (ten dimensions: cheaper than numpy calls).
        """
        w_c, thr = self.config.change_window, self.config.change_threshold
        new = self.rsst._scored(t)
        hist = np.concatenate([self._tail, new])  # scores q0 - len(tail) .. q0 + B - 1
        q0, n_new = self._n_scored, new.shape[0]
        q = q0 + np.arange(n_new)
        agg = np.empty_like(new)
        full = q >= w_c - 1
        if full.any():
            q_full = q[full, None]
            slot_q = q_full - (q_full - np.arange(w_c)) % w_c  # the score in each slot
            agg[full] = np.add.reduce(hist[slot_q - (q0 - self._tail.shape[0])], axis=1) / w_c
        for b in np.flatnonzero(~full).tolist():  # the first w_c - 1: slots 0 .. q
            agg[b] = np.add.reduce(hist[: q[b] + 1], axis=0) / (q[b] + 1)
        self._tail = hist[max(0, hist.shape[0] - (w_c - 1)) :].copy()
        above = agg > thr
        self._first, self._agg, self._agg_rows = t, agg, list(agg)
        self._agg_list, self._above = agg.tolist(), above.tolist()
        self._any_above = above.any(axis=1).tolist()

    def _step(self, scores: np.ndarray, t: int) -> ChangePoint | None:
        """Aggregate the scores of sample `t`, threshold, follow the peak, announce."""
        c = self.config
        b = t - self._first
        if not 0 <= b < len(self._agg_rows):
            self._aggregate(t)
            b = 0
        self._n_scored += 1
        self.last_scores, self.last_aggregate, self.last_scored_t = scores, self._agg_rows[b], t
        armed, quiet = self._armed, self._quiet_until
        search = self._search
        if not self._any_above[b]:  # nothing above: only re-arming
            if self._disarmed:
                # a disarmed dimension re-arms once it is quiet and below the threshold
                for k in [k for k in self._disarmed if t > quiet[k]]:
                    armed[k] = True
                    self._disarmed.remove(k)
            if search is None:
                return None
            live = []
        else:
            above, agg = self._above[b], self._agg_list[b]
            for k in [k for k in self._disarmed if not above[k] and t > quiet[k]]:
                armed[k] = True
                self._disarmed.remove(k)
            live = [k for k in range(self.n_dims) if above[k] and armed[k]]
            if search is None:
                if not live:
                    return None
                best = max(agg[k] for k in live)
                self._search = {"start": t, "best_t": t, "best": best, "dims": set(live)}
                return None
            search["dims"].update(live)
            if live:
                peak = max(agg[k] for k in live)
                if peak > search["best"]:
                    search["best"], search["best_t"] = peak, t
        if t - search["best_t"] < c.peak_window and t - search["start"] < 2 * c.peak_window - 1:
            return None
        return self._announce()

    def _announce(self) -> ChangePoint:
        search, self._search = self._search, None
        dims = sorted(search["dims"])
        for k in dims:
            if self._armed[k]:
                self._armed[k] = False
                self._disarmed.append(k)
            self._quiet_until[k] = search["best_t"] + self.config.refractory
        return ChangePoint(t=search["best_t"] - self._shift, dims=tuple(dims),
                           score=search["best"])

    def flush(self) -> ChangePoint | None:
        """End of stream: announce the change whose peak is being followed, if any."""
        return self._announce() if self._search is not None else None

    def process(self, X) -> list[ChangePoint]:
        """Feed every row of `X` through `update` and return the changes announced.

        Raises
        ------
        InputError
            `X` is not a finite numeric ``(T, n_dims)`` array; nothing changes.
        """
        X = check_matrix(X, self.n_dims)
        found = []
        for row in X:
            cp = self.update(row)
            if cp is not None:
                found.append(cp)
        return found
