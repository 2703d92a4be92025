"""What the concept learner tells its observers: small frozen records, one per decision.

Every event carries ``t``, the sample index (in the stream) of the change point it is about, and
``decided``, the index of the sample whose arrival produced it: the learner decides about a change
point once ``l_max`` samples after it have arrived (Algorithm 1, line 4), so
``decided >= t + l_max`` for everything but `ChangePointEvent` (``decided = t + detector lag``).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "ChangePointEvent",
    "Consolidation",
    "Discovery",
    "Eviction",
    "Event",
    "FailedDiscovery",
    "Growth",
    "Match",
    "Promotion",
    "Split",
]


@dataclass(frozen=True)
class ChangePointEvent:
    """The detector announced a change (Algorithm 1, line 3).

    Attributes
    ----------
    t, decided : int
        The change's sample index and the sample at which it was announced.
    dims : tuple of int
        The dimensions whose aggregated score exceeded T_c.
    score : float
        The detector's score of the change.
    window : bool
        Whether a window of ``2 l_max`` samples centred on it can be cut (False near the start of
        the stream, where it would begin before sample 0; such a change is not acted upon).
    """

    t: int
    decided: int
    dims: tuple[int, ...]
    score: float
    window: bool = True


@dataclass(frozen=True)
class Match:
    """A window was assimilated into a concept (Algorithm 1, lines 5-6 or 8-9).

    Attributes
    ----------
    t, decided : int
        Change point and decision sample.
    concept_id : int
        The matched concept.
    memory : str
        ``"long"`` or ``"short"``.
    p_value : float
        p-value of the one-sided t-test (H0: mean distance <= mu).
    offset : int
        Start of the matching subsequence in the window.
    start, stop : int
        The matching subsequence in the stream.
    distance : float
        Its mean point-wise distance to the center before the update (Eq. 4's ``mu_bar``).
    n_accepted : int
        How many concepts of that memory passed the test (more than one: ambiguous).
    repeat : bool
        The subsequence overlaps an instance that a concept already holds: it was not counted
        again (see ``LearnerConfig.count_repeats``).
    """

    t: int
    decided: int
    concept_id: int
    memory: str
    p_value: float
    offset: int
    start: int
    stop: int
    distance: float
    n_accepted: int = 1
    repeat: bool = False


@dataclass(frozen=True)
class Promotion:
    """A short-term concept reached ``n > n_min`` and moved to long-term memory (lines 10-12)."""

    t: int
    decided: int
    concept_id: int
    n: int


@dataclass(frozen=True)
class Consolidation:
    """A short-term concept moved to long-term memory as learning stopped (ours, not the paper's).

    `ConceptLearner.consolidate` moves every short-term concept with at least its
    ``min_instances`` instances; ``t`` and ``decided`` are the last sample seen.
    """

    t: int
    decided: int
    concept_id: int
    n: int


@dataclass(frozen=True)
class Discovery:
    """Constrained motif discovery created a concept in short-term memory (Algorithm 2, line 21).

    Attributes
    ----------
    t, decided : int
        Change point and decision sample.
    concept_id : int
        The new concept.
    dims : tuple of int
        Its dimensions.
    length : int
        Its length in samples.
    occurrences : tuple of (int, int)
        Its two instances in the stream.
    partner_t : int
        The change point of the working-memory window the new window was paired with.
    """

    t: int
    decided: int
    concept_id: int
    dims: tuple[int, ...]
    length: int
    occurrences: tuple[tuple[int, int], ...]
    partner_t: int


@dataclass(frozen=True)
class Growth:
    """A concept grew past its ends where its recent instances agree (ours; `smcl.growth`).

    Attributes
    ----------
    t, decided : int
        Change point and decision sample of the match that let it grow.
    concept_id : int
        The concept.
    memory : str
        ``"short"`` or ``"long"``.
    left, right : int
        Samples added before its start and after its end.
    length, before : int
        Its length after and before.
    """

    t: int
    decided: int
    concept_id: int
    memory: str
    left: int
    right: int
    length: int
    before: int


@dataclass(frozen=True)
class Split:
    """A concept split in two on a sensor it did not hold (ours; `smcl.split`).

    Attributes
    ----------
    t, decided : int
        Change point and decision sample of the match after which it split.
    concept_id, new_id : int
        The concept that split (it keeps the staying exemplars) and the new one.
    memory : str
        ``"short"`` or ``"long"``: where both are.
    sensor : int
        The sensor that decided the split.
    dims : tuple of int
        The sensors both took in.
    moved : int
        Exemplars that went to the new concept.
    """

    t: int
    decided: int
    concept_id: int
    new_id: int
    memory: str
    sensor: int
    dims: tuple[int, ...]
    moved: int


@dataclass(frozen=True)
class FailedDiscovery:
    """Motif discovery found no sensorimotor motif; the window joined W (lines 15-18).

    Attributes
    ----------
    t, decided : int
        Change point and decision sample.
    perceptual, motor : int
        Motifs found but dropped because all their dimensions were sensors, or motors.
    compared : int
        How many working-memory windows the new window was compared with.
    """

    t: int
    decided: int
    perceptual: int = 0
    motor: int = 0
    compared: int = 0


@dataclass(frozen=True)
class Eviction:
    """Something left a full memory to make room.

    Attributes
    ----------
    t, decided : int
        Change point and decision sample of the decision that made room.
    memory : str
        ``"working"`` (the oldest window, line 16) or ``"short"`` (the lightest, then oldest,
        concept).
    item : int
        The evicted concept's id, or the evicted window's change point.
    """

    t: int
    decided: int
    memory: str
    item: int


Event = (ChangePointEvent | Match | Promotion | Consolidation | Discovery | FailedDiscovery
         | Eviction | Growth | Split)
