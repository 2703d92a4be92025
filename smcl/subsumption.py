"""Partial concepts: find the concepts that are part of a longer one, and fold them into it.

The paper's open problem: "partial concepts had activation levels higher than the corresponding
full concept". A partial concept is a piece of a longer pattern that the learner also knows. As a
behavior it predicts its piece as well as the full concept does, over fewer steps, and wins while
the full one is still being judged on the rest.

We decide *subsumption* with the learner's own test: concept A is subsumed by concept B when B is
longer, B covers A's dimensions, and A *matches inside B's center* (pattern matching, the one-sided
t-test of ``smcl.matching``, against A's own ``mu``) — the same test that would have assimilated
an instance of A into A. `merge_subsumed` then folds every subsumed concept into the one that
holds it (its occurrences join the container's; its statistics are dropped, since they describe a
piece) and removes it, so that only whole concepts act as behaviors. Nothing here uses ground
truth.

The learner's test sees only a concept's statistics on its own dimensions, and the partial
concepts of the scoring mostly escape it: their dimensions are not the whole's (docs/experiment.md).
`find_parts` asks the robot's experience instead: concept A is *part* of concept B when B is
clearly longer and the stretches A's exemplars lived, on every sensor, are found in B's exemplars
about as closely as in A's own other exemplars. A concept behavior then *defers* to the wholes it
is part of (`smcl.concept_behavior.ConceptBehavior.defer_to`): each whole takes the part's
evidence, so the part is never more active than a whole of it.
"""

from __future__ import annotations

import copy
from collections.abc import Collection, Sequence

import numpy as np

from smcl.distance import sliding_distance
from smcl.errors import ConfigError
from smcl.matching import match_pattern


def find_subsumed(concepts: Sequence, *, n_dims: int, level: float = 0.05,
                  stretches: Sequence[float] = (0.0,), part_ratio: float | None = None
                  ) -> dict[int, int]:
    """Return ``{id of a subsumed concept: id of the concept that holds it}``.

    Parameters
    ----------
    concepts : sequence of Concept
        Usually the long-term memory.
    n_dims : int
        Width of the sensorimotor vector the concepts index into.
    level : float
        Significance level of the matching t-test (the learner's ``match_level``).
    stretches : sequence of float
        Time stretches tried by the matcher (the learner's ``match_stretches``).
    part_ratio : float in (0, 1], optional
        A concept holds a part only if the part is at most this share of its length; None
        (default): any shorter concept may be a part. Below 1 it keeps concepts of nearly equal
        length (duplicates, two readings of one pattern) apart and folds only pieces.

    Raises
    ------
    ValueError
        If `part_ratio` is not a number in (0, 1].

    Notes
    -----
    When several concepts hold A, the longest wins (then the one with most instances), so that a
    chain of parts folds into the whole. A concept never holds itself, and two concepts of equal
    length never hold each other.
    """
    if part_ratio is not None and (isinstance(part_ratio, bool)
                                   or not isinstance(part_ratio, (int, float))
                                   or not 0 < part_ratio <= 1):
        raise ValueError(f"part_ratio must be a number in (0, 1] or None, got {part_ratio!r}")
    out: dict[int, int] = {}
    by_length = sorted(concepts, key=lambda c: (-c.length, -c.n, c.id))
    for part in concepts:
        dims = set(part.dims)
        for whole in by_length:
            if whole.length <= part.length or not dims <= set(whole.dims):
                continue
            if part_ratio is not None and part.length > part_ratio * whole.length:
                continue
            window = np.zeros((whole.length, n_dims))
            window[:, list(whole.dims)] = whole.center
            result = match_pattern(window, [part], level=level, stretches=stretches)
            if result.concept is not None:
                out[part.id] = whole.id
                break
    return out


def merge_subsumed(concepts: Sequence, *, n_dims: int, level: float = 0.05,
                   stretches: Sequence[float] = (0.0,), part_ratio: float | None = None
                   ) -> tuple[list, dict[int, int]]:
    """Fold every subsumed concept into the concept that holds it.

    `n_dims`, `level`, `stretches` and `part_ratio` as in `find_subsumed`.

    Returns
    -------
    concepts : list of Concept
        Copies of the concepts that are not part of another, in the original order; a container's
        ``occurrences`` (and ``exemplars``) include those of the parts it absorbed.
    merged : dict
        ``{absorbed id: container id}`` (after following chains to the outermost container).
    """
    holds = find_subsumed(concepts, n_dims=n_dims, level=level, stretches=stretches,
                          part_ratio=part_ratio)

    def outermost(cid: int) -> int:
        while cid in holds:  # terminates: a container is strictly longer than its part
            cid = holds[cid]
        return cid

    merged = {part: outermost(part) for part in holds}
    kept = {c.id: copy.deepcopy(c) for c in concepts if c.id not in merged}
    for c in concepts:
        if c.id in merged:
            container = kept[merged[c.id]]
            container.occurrences = sorted(set(container.occurrences) | set(c.occurrences))
            container.exemplars = [*container.exemplars, *copy.deepcopy(c.exemplars)]
    return [kept[c.id] for c in concepts if c.id in kept], merged


def find_parts(concepts: Sequence, n_sensors: int, *, containment: float = 0.7,
               length_ratio: float = 0.9, parts: Collection[int] | None = None,
               wholes: Collection[int] | None = None) -> dict[int, tuple[int, ...]]:
    """Return ``{id of a part: ids of the wholes it is part of}``, judged on the exemplars.

    For each concept A with at least two exemplars, the *core* of each exemplar (its central
    ``A.length`` samples, the instance without the context kept around it) is slid over the
    exemplars of every other concept, on the first `n_sensors` columns, and its nearest fit is
    the least mean point-wise squared distance at any offset (within one exemplar). A's *spread*
    is the median nearest fit of its cores among A's own other exemplars; its fit in B the median
    nearest fit among B's. A is part of B when ``B.length >= A.length / length_ratio`` and A's
    fit in B is at most `containment` times its spread: B's instances hold what A's hold as
    closely as A's other instances do. A piece may belong to several longer patterns: every such
    B is a whole of A, the one A fits best first (then the longest). Nothing here uses ground
    truth.

    Parameters
    ----------
    concepts : sequence of Concept
        Usually the long-term memory, with ``exemplars`` (``(L_i, D)`` arrays, D >= n_sensors).
    n_sensors : int
        How many leading columns of an exemplar are sensors (what is compared).
    containment : float > 0
        How much worse than its spread A may fit in B. Default 0.7: B's instances hold A's more
        closely than A's own do. Chosen on the learning chains of experiment seeds 0-5 (the
        scoring's labels, evaluation only): of the links found after each learning session, 2
        of 29 join concepts of different labels at 0.7 (both a wall concept into a corner one),
        4 of 37 at 0.8, 14 of 60 at 1.0 (docs/experiment.md).
    length_ratio : float in (0, 1]
        A part is at most this share of its whole's length (default 0.9: pieces, not two
        readings of one pattern at nearly one length).
    parts, wholes : collection of int, optional
        Only the concepts of these ids may be parts, and only those of these wholes (e.g. the
        short-term memory and the long-term memory, when asking which short-term concepts the
        long-term memory already holds); None (default): any of `concepts`.

    Raises
    ------
    ConfigError
        If `containment` or `length_ratio` is out of range, or `n_sensors` < 1.

    Notes
    -----
    A concept never is its own part, and a whole is strictly longer than its part, so following
    parts to wholes always ends. Concepts without exemplars (or with one) are never parts; a
    concept without exemplars is never a whole.
    """
    for name, value, top in (("containment", containment, None),
                             ("length_ratio", length_ratio, 1.0)):
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not np.isfinite(value) or value <= 0 or (top is not None and value > top)):
            bound = f"in (0, {top}]" if top is not None else "> 0"
            raise ConfigError(f"{name} must be a finite number {bound}, got {value!r}")
    if isinstance(n_sensors, bool) or not isinstance(n_sensors, (int, np.integer)) or n_sensors < 1:
        raise ConfigError(f"n_sensors must be an integer >= 1, got {n_sensors!r}")
    banks = {c.id: _series(c.exemplars, n_sensors) for c in concepts if len(c.exemplars)}
    out: dict[int, tuple[int, ...]] = {}
    for part in concepts:
        if len(part.exemplars) < 2 or (parts is not None and part.id not in parts):
            continue
        cores = [_core(e, part.length, n_sensors) for e in part.exemplars]
        own = banks[part.id]
        spread = _median_fit(cores, own, skip_own=True)
        if not np.isfinite(spread):
            continue
        found = []
        for whole in concepts:
            if (whole.id == part.id or whole.id not in banks
                    or (wholes is not None and whole.id not in wholes)
                    or whole.length * length_ratio < part.length):
                continue
            fit = _median_fit(cores, banks[whole.id])
            if fit <= containment * spread:
                found.append((fit, -whole.length, whole.id))
        if found:
            out[part.id] = tuple(w[2] for w in sorted(found))
    return out


def _core(exemplar, length: int, n_sensors: int) -> np.ndarray:
    """Return the central `length` samples of an exemplar's sensors (all, if it is shorter)."""
    e = np.asarray(exemplar, dtype=float)[:, :n_sensors]
    if e.shape[0] <= length:
        return e
    start = (e.shape[0] - length) // 2
    return e[start:start + length]


def _series(exemplars, n_sensors: int) -> tuple[np.ndarray, np.ndarray]:
    """Exemplars' sensors end to end, and the index of each sample's exemplar."""
    parts = [np.asarray(e, dtype=float)[:, :n_sensors] for e in exemplars]
    owner = np.concatenate([np.full(p.shape[0], i) for i, p in enumerate(parts)])
    return np.concatenate(parts), owner


def _median_fit(cores, bank, *, skip_own: bool = False) -> float:
    """Median over `cores` of each one's nearest fit in `bank`; inf if none fits anywhere.

    With `skip_own`, `bank` is the cores' own concept's, and core ``i`` is not fitted within
    exemplar ``i`` (itself).
    """
    series, owner = bank
    fits = []
    for i, core in enumerate(cores):
        d = _fit_profile(core, series)
        if d.size == 0:
            continue
        length = core.shape[0]
        valid = owner[:d.size] == owner[length - 1:]  # the window lies within one exemplar
        if skip_own:
            valid &= owner[:d.size] != i
        if valid.any():
            fits.append(float(d[valid].min()))
    return float(np.median(fits)) if fits else float("inf")


def _fit_profile(x: np.ndarray, series: np.ndarray) -> np.ndarray:
    """Mean point-wise squared distance of `x` (L, S) to every L-long window of `series` (N, S).

    `smcl.distance.sliding_distance`, pattern matching's own kernel; empty when the series is
    shorter than `x` (an exemplar bank too short to hold the core).
    """
    if series.shape[0] < x.shape[0]:
        return np.empty(0)
    return sliding_distance(series, x)
