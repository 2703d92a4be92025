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
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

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
