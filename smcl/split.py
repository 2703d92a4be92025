"""Concept splitting: a concept whose instances differ on a sensor it lacks becomes two (ours).

A concept holds the dimensions where its first two instances agreed (Algorithm 2). Later
instances are matched on those dimensions only, so two patterns that look alike there but
differ elsewhere fall into one concept. The robot's corners are the case in point: a
wall-following concept over a side sensor and the wheels takes in the passages that turn into
the next wall (where the front sensors light up) as readily as the stretches along one wall
(where they stay dark), and the resulting concept is neither.

The learner can see this in its own exemplars (`Concept.exemplars`: its newest instances over
every dimension). After a match, for every sensor the concept does not hold, each exemplar's
instance either *moves* there (its range over the instance is at least ``active``), stays
*still* (at most ``still``) or is undecided. When some sensor moves in at least ``min_group``
exemplars and stays still in at least ``min_group`` others, the concept splits (the sensor with
the most even split decides; ties go to the lowest index):

- the *moving* exemplars leave with a new concept; the others stay;
- both concepts take in the deciding sensor, and every other foreign sensor that moves in all
  of the leaving exemplars and stays still in all of the staying ones that were still at the
  deciding sensor. So each can tell the other's instances apart from then on;
- the new concept's center is its exemplars' mean over its dimensions (where no exemplar reaches,
  the old center on the old dimensions, the nearest known value on the new ones), ``n`` the
  number of its exemplars, and it takes their occurrences. Its ``mu`` and ``sigma``
  (``mu="center"``, the default since session 25) are the mean and variance of its exemplars'
  mean distances to that center, as accommodation keeps them (Eqs. 4-8); with ``mu="pairs"``
  (the rule of sessions 18-24) the mean and variance of their pairwise mean distances, as a
  discovery's are (Algorithm 2). Over ``k`` instances the mean pairwise distance is
  ``2k / (k - 1)`` times the mean distance to their mean (3 for three), so "pairs" gave the new
  concepts a ``mu`` about three times their parent's: the t-test against it passes encounters
  of other kinds, and such concepts grew impure (docs/learner.md, session 25);
- the old concept keeps its center on its old dimensions (the mean of all its instances), takes
  its staying exemplars' mean on the new ones, adds their mean distance there to ``mu``, and
  gives up the leaving instances' count and occurrences.

The growth contexts of both are dropped (they hold the old dimensions only); growth resumes once
enough new instances are kept. Both count the split in ``Concept.splits``; with a ``depth`` a
concept that many splits made splits no more. Only the exemplars' places in the stream
(`Concept.exemplar_starts`, `Concept.exemplar_spans`) say which rows of an exemplar are its
instance; a concept without them never splits.

``LearnerConfig.split`` (default off) turns it on, ``split_min`` (default 3) is ``min_group``,
``split_active`` and ``split_still`` (0.1 and 0.02) the two levels, ``split_depth`` (default
None) the depth, ``split_mu`` (default "center") the new concept's statistics; docs/learner.md
has the measured effect.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from smcl.concept import Concept
from smcl.config import SPLIT_MU_RULES
from smcl.errors import InputError
from smcl.matching import resample

__all__ = ["MU_RULES", "SplitPlan", "plan_split", "split"]

MU_RULES = SPLIT_MU_RULES  # how a split's new concept takes its mu and sigma


@dataclass(frozen=True)
class SplitPlan:
    """How a concept splits.

    Attributes
    ----------
    sensor : int
        The deciding sensor.
    dims : tuple of int
        The foreign sensors both concepts take in (the deciding one among them), sorted.
    leaving : tuple of int
        Indices of the exemplars that leave with the new concept.
    """

    sensor: int
    dims: tuple[int, ...]
    leaving: tuple[int, ...]


def _instance_rows(concept: Concept, i: int) -> tuple[int, int]:
    """Return the rows ``(r0, r1)`` of exemplar `i` that are its instance (as far as it reaches)."""
    start, (s, t) = concept.exemplar_starts[i], concept.exemplar_spans[i]
    return max(0, s - start), min(concept.exemplars[i].shape[0], t - start)


def _cores(concept: Concept) -> list[np.ndarray | None]:
    """Each exemplar's rows that are its instance (as far as the exemplar reaches), or None."""
    out: list[np.ndarray | None] = []
    for i, ex in enumerate(concept.exemplars):
        r0, r1 = _instance_rows(concept, i)
        out.append(ex[r0:r1] if r1 - r0 >= 2 else None)
    return out


def plan_split(concept: Concept, n_sensors: int, *, active: float, still: float,
               min_group: int, depth: int | None = None) -> SplitPlan | None:
    """Decide whether `concept` splits, and how (the module docstring's rule); None if not.

    A concept that `depth` splits made (``Concept.splits``) splits no more; None: no limit.
    """
    if depth is not None and concept.splits >= depth:
        return None
    k = len(concept.exemplars)
    if len(concept.exemplar_spans) != k or k < 2 * min_group:
        return None
    foreign = [d for d in range(n_sensors) if d not in concept.dims]
    if not foreign:
        return None
    cores = _cores(concept)
    known = [i for i, c in enumerate(cores) if c is not None]
    if len(known) < 2 * min_group:
        return None
    spread = np.array([np.ptp(cores[i][:, foreign], axis=0) for i in known])  # (known, foreign)
    moving, resting = spread >= active, spread <= still
    even = np.minimum(moving.sum(axis=0), resting.sum(axis=0))
    j = int(np.argmax(even))
    if even[j] < min_group:
        return None
    leave, stay = moving[:, j], resting[:, j]
    dims = tuple(d for q, d in enumerate(foreign)
                 if moving[leave, q].all() and resting[stay, q].all())
    return SplitPlan(sensor=foreign[j], dims=dims,
                     leaving=tuple(known[i] for i in np.flatnonzero(leave)))


def _placed(concept: Concept, i: int) -> np.ndarray:
    """Exemplar `i`'s instance at the concept's length, all dimensions, NaN where it is not kept."""
    ex, (s, t) = concept.exemplars[i], concept.exemplar_spans[i]
    lead = s - concept.exemplar_starts[i]  # the instance's first row in the exemplar
    rows = np.full((t - s, ex.shape[1]), np.nan)
    r0, r1 = _instance_rows(concept, i)
    if r1 > r0:
        rows[r0 - lead:r1 - lead] = ex[r0:r1]
    return resample(rows, concept.length) if rows.shape[0] != concept.length else rows


def _fill(center: np.ndarray, fallback: np.ndarray | None) -> np.ndarray:
    """Fill the NaNs of `center`: from `fallback` where given, else the nearest known row."""
    out = center.copy()
    for q in range(out.shape[1]):
        col = out[:, q]
        bad = np.isnan(col)
        if not bad.any():
            continue
        if fallback is not None and not np.isnan(fallback[:, q]).all():
            col[bad] = fallback[bad, q]
            continue
        good = np.flatnonzero(~bad)
        col[bad] = col[good[np.abs(np.flatnonzero(bad)[:, None] - good).argmin(axis=1)]]
    return out


def _mean(stack: np.ndarray) -> np.ndarray:
    """Return the mean over instances, ignoring NaN (NaN where no instance is known)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: filled by the caller
        return np.nanmean(stack, axis=0)


def _distance(x: np.ndarray, y: np.ndarray) -> float:
    """Mean point-wise distance over the rows where both are known (NaN if none are)."""
    d = np.sum((x - y) ** 2, axis=1)
    d = d[~np.isnan(d)]
    return float(d.mean()) if d.size else float("nan")


def split(concept: Concept, plan: SplitPlan, *, new_id: int, born: int,
          mu: str = "center") -> Concept:
    """Split `concept` by `plan`: change it in place and return the new concept.

    `mu`: ``"center"`` (default), the new concept's ``mu`` and ``sigma`` from its instances'
    distances to its center; ``"pairs"``, from their pairwise distances (the module docstring).
    """
    if mu not in MU_RULES:
        raise InputError(f"mu must be one of {MU_RULES}, got {mu!r}")
    placed = [_placed(concept, i) for i in range(len(concept.exemplars))]
    dims = tuple(sorted(set(concept.dims) | set(plan.dims)))
    old = [dims.index(d) for d in concept.dims]
    new = [dims.index(d) for d in plan.dims]
    leaving = set(plan.leaving)
    go = [i for i in range(len(placed)) if i in leaving]
    stay = [i for i in range(len(placed)) if i not in leaving]

    # the new concept: its exemplars' statistics, as a discovery's
    inst = np.stack([placed[i][:, dims] for i in go])
    fallback = np.full((concept.length, len(dims)), np.nan)
    fallback[:, old] = concept.center
    center = _fill(_mean(inst), fallback)
    if mu == "center":
        gaps = [_distance(inst[a], center) for a in range(len(go))]
    else:
        gaps = [_distance(inst[a], inst[b]) for a in range(len(go)) for b in range(a + 1, len(go))]
    gaps = np.array([g for g in gaps if np.isfinite(g)])
    spans = {concept.exemplar_spans[i] for i in go}
    child = Concept(
        id=new_id, center=center, dims=dims,
        mu=float(gaps.mean()) if gaps.size else concept.mu,
        sigma=float(gaps.var()) if gaps.size else concept.sigma,
        n=len(go), kind=concept.kind,
        occurrences=[o for o in concept.occurrences if o in spans],
        born=born, constant_dims=concept.constant_dims,
        exemplars=[concept.exemplars[i] for i in go],
        exemplar_starts=[concept.exemplar_starts[i] for i in go],
        exemplar_spans=[concept.exemplar_spans[i] for i in go],
        found_length=concept.found_length, splits=concept.splits + 1, parent=concept.id,
    )

    # the old concept: its own center on its old dimensions, its staying exemplars' on the new
    rest = np.stack([placed[i][:, plan.dims] for i in stay])
    added = _fill(_mean(rest), None)
    gap = [_distance(r, added) for r in rest]
    gap = [g for g in gap if np.isfinite(g)]
    merged = np.empty((concept.length, len(dims)))
    merged[:, old] = concept.center
    merged[:, new] = added
    concept.center = merged
    concept.dims = dims
    concept.mu = concept.mu + (float(np.mean(gap)) if gap else 0.0)
    concept.n = max(1, concept.n - len(go))
    concept.occurrences = [o for o in concept.occurrences if o not in spans]
    concept.exemplars = [concept.exemplars[i] for i in stay]
    concept.exemplar_starts = [concept.exemplar_starts[i] for i in stay]
    concept.exemplar_spans = [concept.exemplar_spans[i] for i in stay]
    concept.contexts, concept.context_spans = [], []
    concept.splits += 1
    return child

