"""Pattern matching: assimilate the signal around a change point into a known concept.

The paper's ``matchPattern()`` (Algorithm 1, lines 5 and 8; section "Pattern Matching"). For every
concept: the best offset of its center within the window, the point-wise distances there, and a
one-sided one-sample t-test of those distances against the concept's stored ``mu``.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import special

from smcl.concept import Concept
from smcl.distance import _pointwise, _WindowSpectrum
from smcl.errors import InputError

__all__ = ["Candidate", "MatchResult", "TIE_RULES", "match_pattern", "resample", "stretched"]

TIE_RULES = ("best", "unique")


@dataclass(frozen=True)
class Candidate:
    """One concept's test against a window.

    Attributes
    ----------
    concept_id : int
        The concept tested.
    offset : int
        Start of the best-matching subsequence in the window.
    distance : float
        Mean point-wise distance there, ``D(sm_j, c_k)``.
    p_value : float
        p-value of the one-sided t-test of H0 "mean distance <= mu_k".
    accepted : bool
        H0 was not rejected at the matching level.
    length : int
        Length of the tested subsequence (the concept's, or its stretched center's).
    stretch : float
        The relative time stretch of the center that matched best.
    """

    concept_id: int
    offset: int
    distance: float
    p_value: float
    accepted: bool
    length: int = 0
    stretch: float = 0.0


@dataclass(frozen=True)
class MatchResult:
    """The outcome of matching a window against one memory.

    Attributes
    ----------
    concept : Concept or None
        The matched concept, None when no match was announced.
    candidate : Candidate or None
        Its test.
    candidates : tuple of Candidate
        The tests of every concept, in memory order.
    n_accepted : int
        How many concepts passed the test; more than one is the case the paper leaves open.
    """

    concept: Concept | None
    candidate: Candidate | None
    candidates: tuple[Candidate, ...]
    n_accepted: int

    @property
    def ambiguous(self) -> bool:
        """Whether several concepts passed the test."""
        return self.n_accepted > 1


def match_pattern(
    window,
    concepts: Sequence[Concept],
    *,
    level: float,
    ties: str = "best",
    stretches: Sequence[float] = (0.0,),
    around: tuple[int, int] | None = None,
    spectrum: _WindowSpectrum | None = None,
) -> MatchResult:
    """Match the window around a change point against the concepts of one memory.

    Parameters
    ----------
    window : array_like, shape (T, D)
        The sensorimotor signal ``s`` around the change point (all D dimensions).
    concepts : sequence of Concept
        One memory's concepts; those longer than the window are skipped.
    level : float
        Significance level of the t-test: a concept passes when H0 is not rejected, ``p >= level``.
    ties : {"best", "unique"}
        When several concepts pass: ``"best"`` announces the one with the lowest distance relative
        to its ``mu``; ``"unique"`` (the paper's literal reading) announces none.
    stretches : sequence of float
        Relative time stretches of the center tried besides its own length (``0.0``): the center
        resampled to ``round(L (1 + s))`` samples. The best (stretch, offset) by mean distance is
        tested. ``(0.0,)`` is the paper's matching.
    around : (int, int), optional
        Only subsequences overlapping ``window[around[0]:around[1]]`` (the change point's
        neighbourhood) are candidates. None (the paper's): any offset of the window.
    spectrum : smcl.distance._WindowSpectrum, optional
        The window's spectra and sliding sums, when the caller matches the same window against
        several memories (the learner: long-term, then short-term) and builds them once; made
        here when None.

    Returns
    -------
    MatchResult

    Notes
    -----
    "The point-wise distance d(sm_j, c_i) is calculated between every subsequence of sm of the
    length |c_i| and every [...] concept C_i. These distances are then compared with stored mean
    [...] using a single-sided t-test." The subsequence tested is the one at the best offset (the
    smallest mean distance). H0 is "measured mean is less or equal stored mean"; the paper says a
    match is announced when H0 "was rejected for only one concept", which inverts its own logic: a
    match is announced when H0 is *not* rejected, for exactly one concept. A constant distance
    series (zero variance) makes the t statistic undefined: it passes iff its value is <= mu.
    Trying stretched centers is ours: a concept built from two instances of similar speed has a
    small mu that a third instance, 10 % faster, exceeds by its misalignment alone.
    """
    if ties not in TIE_RULES:
        raise InputError(f"ties must be one of {TIE_RULES}, got {ties!r}")
    window = np.asarray(window, dtype=np.float64)
    if window.ndim != 2:
        raise InputError(f"window must be a (T, D) array, got shape {window.shape}")
    if not np.all(np.isfinite(window)):
        raise InputError("window has non-finite values (NaN or inf)")
    candidates = []
    by_id = {}
    if spectrum is None and concepts:
        spectrum = _WindowSpectrum(window)
    for concept in concepts:
        candidate = _test(window, spectrum, concept, level, stretches, around)
        if candidate is not None:
            candidates.append(candidate)
            by_id[concept.id] = concept
    accepted = [c for c in candidates if c.accepted]
    chosen = None
    if len(accepted) == 1 or (accepted and ties == "best"):
        chosen = min(accepted, key=lambda c: _relative(c, by_id[c.concept_id]))
    return MatchResult(
        concept=None if chosen is None else by_id[chosen.concept_id],
        candidate=chosen,
        candidates=tuple(candidates),
        n_accepted=len(accepted),
    )


def _relative(candidate: Candidate, concept: Concept) -> float:
    return candidate.distance / max(concept.mu, np.finfo(float).tiny)


def _test(window: np.ndarray, spectrum: _WindowSpectrum, concept: Concept, level: float,
          stretches, around=None) -> Candidate | None:
    dims = list(concept.dims)
    sub = window[:, dims]
    centers = list(zip((float(s) for s in stretches), _stretched_all(concept.center, stretches),
                       strict=True))
    centers = [(s, c) for s, c in centers if 1 <= c.shape[0] <= window.shape[0]]
    # the offsets o a candidate may take: with `around`, those whose [o, o + length) overlaps
    # [around[0], around[1]); only they are computed
    spans = []
    for _, center in centers:
        n_offsets = window.shape[0] - center.shape[0] + 1
        spans.append((0, n_offsets) if around is None else
                     (max(0, around[0] - center.shape[0] + 1), min(n_offsets, around[1])))
    centers = [(s, c, span) for (s, c), span in zip(centers, spans, strict=True)
               if span[1] > span[0]]
    if not centers:
        return None
    profiles = spectrum.sliding_many(dims, [c for _, c, _ in centers],
                                     spans=[span for _, _, span in centers])
    best = None
    for (stretch, center, (lo, _)), profile in zip(centers, profiles, strict=True):
        at = int(np.argmin(profile))
        if best is None or profile[at] < best[0]:
            best = (float(profile[at]), lo + at, center, stretch)
    if best is None:
        return None
    _, offset, center, stretch = best
    d = _pointwise(sub[offset : offset + center.shape[0]], center)
    p = _p_greater(d, concept.mu)
    return Candidate(
        concept_id=concept.id,
        offset=offset,
        distance=float(d.mean()),
        p_value=p,
        accepted=p >= level,
        length=int(center.shape[0]),
        stretch=stretch,
    )


# A concept's stretched centers, by the center's bytes: a concept is matched against many
# windows between two changes of its center (each accommodation makes a new one).
_STRETCHED: dict = {}
_STRETCHED_KEPT = 256
_STRETCHED_LOCK = threading.Lock()


def _stretched_all(center: np.ndarray, stretches) -> list[np.ndarray]:
    """`stretched` of `center` for each of `stretches`; the resampled ones kept by its bytes.

    The same arrays as `stretched` makes, without resampling a concept's center again for
    every window it is matched against: a resampled center is a pure function of the center's
    values, layout and the stretch. A stretch that keeps the length
    gives `center` itself, as `stretched` does: its memory order (a center cut from the
    stream by fancy indexing is F-ordered) steers how its distances are summed, to the bit.
    """
    stretches = tuple(float(s) for s in stretches)
    key = (center.shape, center.strides, center.dtype.str, center.tobytes(), stretches)
    found = _STRETCHED.get(key)
    if found is None:
        found = [stretched(center, s) for s in stretches]
        found = [None if c is center else c for c in found]
        for c in found:
            if c is not None:
                c.flags.writeable = False
        with _STRETCHED_LOCK:  # learners in several threads share the dict
            if len(_STRETCHED) >= _STRETCHED_KEPT:
                del _STRETCHED[next(iter(_STRETCHED))]  # the oldest
            _STRETCHED[key] = found
    return [center if c is None else c for c in found]


def stretched(series: np.ndarray, stretch: float) -> np.ndarray:
    """Return `series` (L, D) linearly resampled to ``round(L (1 + stretch))`` samples."""
    return resample(series, max(1, int(round(series.shape[0] * (1.0 + stretch)))))


def resample(series: np.ndarray, target: int) -> np.ndarray:
    """Return `series` (L, D) linearly resampled to `target` samples (ends kept in place)."""
    length = series.shape[0]
    if target == length:
        return series
    if length == 1:
        return np.repeat(series, target, axis=0)
    pos = np.linspace(0.0, length - 1.0, target)
    grid = np.arange(length)
    return np.stack([np.interp(pos, grid, series[:, k]) for k in range(series.shape[1])], axis=1)


def _p_greater(d: np.ndarray, mu: float) -> float:
    """p-value of the one-sided one-sample t-test of H0 "mean(d) <= mu".

    ``t = (mean(d) - mu) / sqrt(var(d, ddof=1) / n)``, ``p = P(T_{n-1} > t)``: the arithmetic
    of ``scipy.stats.ttest_1samp(d, mu, alternative="greater")``, step for step (the same
    numbers, tested), without its array-API and NaN-policy layers, which cost 25 times the test
    itself at these sizes.
    """
    if d.size < 2 or np.ptp(d) == 0.0:
        return 1.0 if float(d.mean()) <= mu else 0.0
    n = d.shape[0]
    with np.errstate(all="ignore"):  # near-constant or huge series: p is still defined, or NaN
        mean = np.mean(d, axis=0)
        centred = d - np.mean(d, axis=0, keepdims=True)
        var = np.mean(centred**2, axis=0) * np.divide(n, n - 1)
        t = np.divide(mean - np.asarray(mu), np.sqrt(var / n))
        p = float(special.stdtr(np.float64(n - 1), -t))
    if math.isnan(p):
        return 1.0 if float(d.mean()) <= mu else 0.0
    return p
