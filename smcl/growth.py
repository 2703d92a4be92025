"""Concept growth: a concept extends past its ends where its instances go on agreeing (ours).

The paper fixes a concept's extent once, at discovery, from its first two instances (Algorithm 2,
lines 10-14). When one of them was cut short (an encounter that ended early, a second change
nearby), the concept stays a part of the pattern its later instances share: a *partial* concept
in the paper's words. Growth lets the evidence of later instances decide the extent:

1. The learner keeps, beside each recent instance, ``grow_margin`` samples of the stream on each
   side over the concept's dimensions (``Concept.contexts``, the instance at
   ``Concept.context_spans``).
2. After a match, once at least ``grow_min`` instances are kept, each side is tried outwards. At
   every step outwards the *consensus* of the instances is their point-wise median; an instance
   agrees at a step when its mean point-wise distance to the consensus over the ``w_hat``
   samples from there is below ``grow_tolerance`` times the concept's ``mu`` (its instances'
   own mean distance to its center). A step is good when at least ``grow_agree`` of the kept
   instances agree there (an instance without context that far disagrees) and the consensus is
   not constant on the concept's sensors there (silence is trivial, as in discovery).
3. The extension ends, as CMD's ``"frontier_gap"`` extension does, after more than ``w_hat``
   steps in a row that are not good; it keeps up to the last good frontier, less the tail where
   the consensus's sensors no longer change.
4. The concept takes the consensus over the extension: ``center`` grows, ``mu`` and ``sigma``
   take the extension's distances in (below), every occurrence and every kept span grows by as
   much, and the total length stays at most ``L_max`` and at most ``grow_cap`` (2) times the
   length the concept was found with: without that cap, a concept whose instances met their next
   object at once could grow across two encounters (Avoid gives every encounter the same 14 s
   and the same leaving turn), seed 2 of docs/experiment.md.

With ``d_i`` the mean distance of supporting instance i to the consensus over the extension of
``e`` samples, and ``L`` the old length: ``mu <- (L mu + e mean_i d_i) / (L + e)`` and
``sigma <- (L^2 sigma + e^2 var_i d_i) / (L + e)^2`` (the mean and variance of a per-instance
mean distance over the longer concept, the two parts taken as independent). The supporting
instances are those that agree at half the extension's steps or more.

``LearnerConfig.grow=False`` is the paper's fixed extent. Measured in docs/learner.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smcl.concept import Concept


@dataclass(frozen=True)
class Extent:
    """How far one side of a concept can grow: ``steps`` samples of ``consensus``."""

    steps: int
    consensus: np.ndarray  # (steps, len(dims)), in stream order
    distances: np.ndarray  # (supporters,) mean distance of each supporter over the extension


def side_extent(contexts, spans, sensor_cols, *, side: str, w_hat: int, tolerance: float,
                agree: float, limit: int) -> Extent:
    """Measure how far the instances agree beyond one end of a concept.

    Parameters
    ----------
    contexts : list of numpy.ndarray, each (L_i, D)
        The kept stretches of the stream, over the concept's dimensions.
    spans : list of (int, int)
        Where each instance sits in its stretch.
    sensor_cols : sequence of int
        The columns of the stretches that are sensors (the triviality test looks at these).
    side : {"left", "right"}
        Which end.
    w_hat : int
        Frontier length (CMD's seed length ŵ).
    tolerance : float
        An instance agrees while its frontier distance to the consensus stays below this.
    agree : float
        Share of the instances that must agree at a step.
    limit : int
        Most samples to grow.

    Returns
    -------
    Extent
        ``steps = 0`` when the instances do not agree right beyond the end.
    """
    n = len(contexts)
    dims = contexts[0].shape[1]
    empty = Extent(0, np.zeros((0, dims)), np.zeros(0))
    if n == 0 or limit < 1:
        return empty
    seqs = np.full((n, limit, dims), np.nan)
    for i, (ctx, (i0, i1)) in enumerate(zip(contexts, spans, strict=True)):
        part = ctx[i1:i1 + limit] if side == "right" else ctx[max(0, i0 - limit):i0][::-1]
        seqs[i, :len(part)] = part
    have = ~np.isnan(seqs[:, :, 0])                         # (n, limit)
    if have.sum(axis=0)[0] < agree * n:
        return empty
    reach = int(np.flatnonzero(have.sum(axis=0) >= agree * n)[-1]) + 1  # enough of them there
    if reach < w_hat:
        return empty
    seqs, have = seqs[:, :reach], have[:, :reach]
    consensus = _median(seqs, have)                         # (reach, dims)
    d = np.where(have, np.nansum((seqs - consensus) ** 2, axis=2), np.inf)  # point-wise
    c = np.cumsum(np.concatenate([np.zeros((n, 1)), d], axis=1), axis=1)
    with np.errstate(invalid="ignore"):
        frontier = (c[:, w_hat:] - c[:, :-w_hat]) / w_hat  # (n, reach - w_hat + 1)
    agrees = frontier < tolerance
    sens = consensus[:, list(sensor_cols)]
    if sens.shape[1]:
        wins = np.lib.stride_tricks.sliding_window_view(sens, w_hat, axis=0)
        live = (np.ptp(wins, axis=-1) > 1e-9).any(axis=1)
    else:
        live = np.ones(frontier.shape[1], dtype=bool)
    good = (agrees.mean(axis=0) >= agree) & live
    steps, bad = 0, 0
    for e, ok in enumerate(good):
        if ok:
            bad, steps = 0, e + w_hat
        else:
            bad += 1
            if bad > w_hat:
                break
    steps = min(steps, limit)
    if sens.shape[1]:  # the last frontier may reach into silence: trim the flat tail
        moving = np.flatnonzero((np.abs(np.diff(sens[:steps], axis=0)) > 1e-9).any(axis=1))
        steps = int(moving[-1]) + 2 if moving.size else 0
    if steps == 0:
        return empty
    span = agrees[:, :max(1, steps - w_hat + 1)]
    support = span.mean(axis=1) >= 0.5
    # each supporter's mean distance over the part of the extension its context reaches
    part = np.where(have[support, :steps], d[support, :steps], 0.0)
    count = have[support, :steps].sum(axis=1)
    dist = part.sum(axis=1)[count > 0] / count[count > 0]
    ext = consensus[:steps]
    return Extent(steps, ext if side == "right" else ext[::-1], dist)


def _median(seqs: np.ndarray, have: np.ndarray) -> np.ndarray:
    """Point-wise median over the instances present at each step (NaN-free where any is)."""
    out = np.zeros(seqs.shape[1:])
    counts = have.sum(axis=0)
    full = counts == seqs.shape[0]
    if full.any():
        out[full] = np.median(seqs[:, full], axis=0)
    some = (counts > 0) & ~full
    if some.any():
        out[some] = np.nanmedian(seqs[:, some], axis=0)
    return out


def grow(concept: Concept, n_sensors: int, *, w_hat: int, tolerance: float, agree: float,
         margin: int, l_max: int, min_instances: int, cap: float | None = None
         ) -> tuple[int, int]:
    """Grow `concept` in place where its kept instances agree; return ``(left, right)`` grown.

    See the module docstring for the rule. Nothing changes (``(0, 0)``) when fewer than
    `min_instances` contexts are kept, or when the concept is already ``l_max`` long, or
    `cap` times as long as it was found (``Concept.found_length``; None: no such cap).
    """
    contexts, spans = concept.contexts, concept.context_spans
    if not concept.found_length:  # a concept from before the field: as long as it is now
        concept.found_length = concept.length
    longest = l_max if cap is None else min(l_max, int(cap * concept.found_length))
    if len(contexts) < min_instances or concept.length >= longest:
        return 0, 0
    sensor_cols = [j for j, k in enumerate(concept.dims) if k < n_sensors]
    tol = tolerance * max(concept.mu, np.finfo(float).tiny)
    room = longest - concept.length
    right = side_extent(contexts, spans, sensor_cols, side="right", w_hat=w_hat, tolerance=tol,
                        agree=agree, limit=min(margin, room))
    room -= right.steps
    left = side_extent(contexts, spans, sensor_cols, side="left", w_hat=w_hat, tolerance=tol,
                       agree=agree, limit=min(margin, room))
    if left.steps == 0 and right.steps == 0:
        return 0, 0
    length = concept.length
    mu, sigma = concept.mu, concept.sigma
    for ext in (left, right):
        e = ext.steps
        if e and ext.distances.size:
            mu = (length * mu + e * float(ext.distances.mean())) / (length + e)
            sigma = (length ** 2 * sigma + e ** 2 * float(ext.distances.var())) / (length + e) ** 2
        length += e
    concept.center = np.vstack([left.consensus, concept.center, right.consensus])
    concept.mu, concept.sigma = float(mu), float(sigma)
    a, b = left.steps, right.steps
    concept.occurrences = [(max(0, s - a), t + b) for s, t in concept.occurrences]
    concept.exemplar_spans = [(max(0, s - a), t + b) for s, t in concept.exemplar_spans]
    concept.context_spans = [
        (max(0, i0 - a), min(len(ctx), i1 + b))
        for ctx, (i0, i1) in zip(contexts, spans, strict=True)
    ]
    return a, b
