"""The concept learner: Algorithm 1 of the paper, line by line.

::

    1: procedure CL(L_min, L_max, n_min, LM, SM, W, sm)
    2:   for each sensorimotor vector sm_t do
    3:     if cpd(sm, t, M, L_max - M) then
    4:       s <- sm(t - L_max - 1 : t + L_max)
    5:       if C_k <- matchPattern(s, LM) then
    6:         Update matched concept (C_k)
    7:       else
    8:         if C_k <- matchPattern(s, SM) then
    9:           Update matched concept (C_k)
    10:          if C_k[n] > n_min then
    11:            LM <- LM U C_k
    12:            SM <- SM - C_k
    13:        else
    14:          CMD(W, s, L_min, SM, alpha, zeta)
    15:          if W is full AND CMD failed then
    16:            Remove oldest member of W
    17:          if CMD failed then
    18:            W <- W U s

Line 4 needs ``L_max`` samples *after* the change point: the learner keeps a ring buffer of the
last ``2 L_max + lag`` samples and decides about a change point ``t`` when sample ``t + L_max - 1``
has arrived, that is ``L_max`` samples (one minute at the paper's 20 Hz) plus the detector's own
lag after the change happened.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Collection, Iterable

import numpy as np

from smcl.change_point import ChangeDetector, ChangePoint
from smcl.concept import Concept
from smcl.config import LearnerConfig
from smcl.distance import _WindowSpectrum
from smcl.errors import ConfigError, InputError, check_matrix, check_vector
from smcl.events import (
    ChangePointEvent,
    Consolidation,
    Discovery,
    Event,
    Eviction,
    FailedDiscovery,
    Growth,
    Match,
    Promotion,
    Split,
)
from smcl.growth import grow
from smcl.matching import MatchResult, match_pattern, resample
from smcl.memory import ConceptMemory, Window, WorkingMemory
from smcl.motif import constrained_motif_discovery, motif_to_concept, same_instance
from smcl.split import plan_split, split

__all__ = ["ConceptLearner"]


class ConceptLearner:
    """Learn sensorimotor concepts from a stream of sensorimotor vectors (Algorithm 1).

    Parameters
    ----------
    config : LearnerConfig, optional
        Every parameter; the paper's defaults when omitted.
    detector : ChangeDetector, optional
        The change point detector (``cpd()``); by default one built from `config`. It must read
        ``n_sensors + n_motors`` dimensions (`ConfigError` otherwise).

    Attributes
    ----------
    config : LearnerConfig
    detector : ChangeDetector
        Its ``last_scores`` / ``last_aggregate`` are the app's to log.
    enabled : bool
        The learner's *enable* port. False keeps detection and matching (concepts are still
        accommodated) but stops discovery, promotion and the working memory (the paper's
        evaluation sessions).
    t : int
        Samples consumed.
    stats : dict
        Counters: change points, windows, matches per memory, ambiguous matches (several concepts
        passed), repeats, CMD calls, discoveries, dropped perceptual and motor motifs, and
        sensorimotor motifs dropped because one of their instances already belongs to a concept,
        growths and splits.

    Notes
    -----
    Events are returned by `update` in the order the decisions were taken. A change point is
    acted upon only if its whole window lies inside the stream (``t >= L_max``). A sensorimotor
    motif one of whose two instances overlaps (by a quarter or more) an instance of a known concept
    does not become a concept: that stretch of the stream is already explained, and a second
    concept of it would only split the matches of the first (the paper is silent). With
    ``explained="dimensions"`` only a concept holding every moving dimension of the motif
    explains its stretch; with ``"none"`` (the paper's) nothing does.
    """

    def __init__(
        self, config: LearnerConfig | None = None, *, detector: ChangeDetector | None = None
    ) -> None:
        self.config = config if config is not None else LearnerConfig()
        c = self.config
        self.detector = detector if detector is not None else ChangeDetector(c)
        width = getattr(self.detector, "n_dims", c.n_dims)
        if width != c.n_dims:
            raise ConfigError(
                f"the detector reads {width} dimensions but the config has "
                f"n_sensors + n_motors = {c.n_dims}"
            )
        self.enabled = True
        self.t = 0
        self._w = WorkingMemory(c.working_memory_size)
        self._sm = ConceptMemory(c.short_term_size)
        self._lm = ConceptMemory(c.long_term_size)
        self._next_id = 0
        lag = max(0, int(getattr(self.detector, "lag", 0)))
        self._capacity = c.window_length + lag + 1
        self._buffer = np.zeros((self._capacity, c.n_dims))
        self._pending: deque[ChangePoint] = deque()
        self.stats = dict.fromkeys(
            (
                "change_points", "windows", "matches_long", "matches_short", "ambiguous",
                "repeats", "cmd_calls", "discoveries", "perceptual_dropped", "motor_dropped",
                "promotions", "claimed_dropped", "growths", "splits", "consolidated",
            ),
            0,
        )

    # ------------------------------------------------------------------ the memories
    @property
    def working_memory(self) -> list[Window]:
        """The windows in W, oldest first."""
        return self._w.as_list()

    @property
    def short_term(self) -> list[Concept]:
        """The concepts in SM."""
        return self._sm.as_list()

    @property
    def long_term(self) -> list[Concept]:
        """The concepts in LM."""
        return self._lm.as_list()

    def load_long_term(self, concepts: Iterable[Concept]) -> None:
        """Start from concepts learned before (e.g. saved by ``smcl.persistence``): put them in LM.

        Parameters
        ----------
        concepts : iterable of Concept
            Concepts over this learner's dimensions.

        Raises
        ------
        InputError
            A concept does not fit this learner (a dimension out of range, a center whose shape
            does not match its dimensions, NaN or inf in its center or statistics, an id already
            in use); nothing is loaded.
        """
        concepts = list(concepts)
        used = {c.id for c in (*self._lm, *self._sm)}
        for c in concepts:
            if not isinstance(c, Concept):
                raise InputError(f"expected Concept objects, got {type(c).__name__}")
            if not c.dims or min(c.dims) < 0 or max(c.dims) >= self.config.n_dims:
                raise InputError(
                    f"concept {c.id}: dims {c.dims} outside 0..{self.config.n_dims - 1}"
                )
            if c.center.ndim != 2 or c.center.shape[1] != len(c.dims) or c.length < 1:
                raise InputError(f"concept {c.id}: center of shape {c.center.shape} for "
                                 f"{len(c.dims)} dims")
            if not (np.all(np.isfinite(c.center)) and np.isfinite(c.mu)
                    and np.isfinite(c.sigma)) or c.mu < 0 or c.sigma < 0 or c.n < 1:
                raise InputError(f"concept {c.id}: center, mu and sigma must be finite "
                                 "(no NaN or inf), mu and sigma >= 0 and n >= 1")
            if c.id in used:
                raise InputError(f"concept id {c.id} is already in use")
            used.add(c.id)
        for c in concepts:
            self._lm.add(c)
            self._next_id = max(self._next_id, c.id + 1)

    # ------------------------------------------------------------------ the stream
    def update(self, x) -> list[Event]:
        """Consume one sensorimotor vector (Algorithm 1, line 2).

        Parameters
        ----------
        x : array_like, shape (n_sensors + n_motors,)
            Sensors first, then motor commands.

        Returns
        -------
        list of Event
            What happened because of this sample (usually nothing).

        Raises
        ------
        InputError
            `x` is not a finite numeric vector of the right length; the learner, its detector
            and its memories are left as they were, and the next good sample continues the stream.
        """
        x = check_vector(x, self.config.n_dims)
        return self._step(x)

    def process(self, X) -> list[Event]:
        """Consume a ``(T, n_sensors + n_motors)`` array; the same as `update` row by row.

        Raises
        ------
        InputError
            `X` is not a finite numeric array of that width; nothing is consumed.
        """
        X = check_matrix(X, self.config.n_dims)
        events: list[Event] = []
        for row in X:
            events.extend(self._step(row))
        return events

    def consolidate(self, min_instances: int, min_length: int = 0, *,
                    exclude: Collection[int] = ()) -> list[Event]:
        """Move every short-term concept with at least `min_instances` instances to LM.

        Ours, not the paper's: meant for the moment learning stops (the experiment calls it at
        the end of each learning session with ``--consolidate``). The paper promotes a concept
        only on the match that takes it past ``n_min`` (Algorithm 1, line 10), so what the
        stream showed two or three times near a session's end never acts; docs/experiment.md
        ("Consolidation") has the measured effect. Concepts move in SM's order; a bounded LM
        evicts as on promotion.

        Parameters
        ----------
        min_instances : int
            At least 1. Concepts are born in SM with two instances, so 2 moves them all.
        min_length : int
            Only concepts at least this many samples long move (0, default: any). A motif
            barely longer than ``l_min`` is more often a piece of its pattern.
        exclude : collection of int
            Ids of short-term concepts that stay where they are (the experiment's
            ``consolidate_skip_parts``: those long-term memory already holds as a part).

        Returns
        -------
        list of Event
            A `Consolidation` per concept moved (and an `Eviction` per concept LM evicted).

        Raises
        ------
        InputError
            `min_instances` is not an integer >= 1, or `min_length` not one >= 0; nothing moves.
        """
        _require_count("min_instances", min_instances, 1)
        _require_count("min_length", min_length, 0)
        last = max(self.t - 1, 0)
        events: list[Event] = []
        for concept in self._sm.as_list():
            if (concept.n < min_instances or concept.length < min_length
                    or concept.id in exclude):
                continue
            self.stats["consolidated"] += 1
            events.append(Consolidation(t=last, decided=last, concept_id=concept.id,
                                        n=concept.n))
            events.extend(self._to_long_term(concept, last, last))
        return events

    def _to_long_term(self, concept: Concept, t: int, now: int) -> list[Event]:
        """Move `concept` from SM to LM; return the eviction it caused there, if any."""
        self._sm.remove(concept)
        evicted = self._lm.add(concept)
        if evicted is None:
            return []
        return [Eviction(t=t, decided=now, memory="long", item=evicted.id)]

    def _step(self, x: np.ndarray) -> list[Event]:
        t = self.t
        cp = self.detector.update(x)  # line 3: cpd()
        self._buffer[t % self._capacity] = x
        self.t = t + 1
        events: list[Event] = []
        if cp is not None:
            self.stats["change_points"] += 1
            start = cp.t - self.config.l_max
            # the window must begin inside the stream and still be in the buffer when decided
            ok = start >= 0 and start >= max(self.t, cp.t + self.config.l_max) - self._capacity
            events.append(ChangePointEvent(t=int(cp.t), decided=t, dims=tuple(cp.dims),
                                           score=float(cp.score), window=ok))
            if ok:
                self._pending.append(cp)
        l_max = self.config.l_max
        while self._pending and self._pending[0].t + l_max <= self.t:
            events.extend(self._decide(self._pending.popleft(), t))
        return events

    def _window(self, cp_t: int) -> tuple[np.ndarray, int]:
        start = cp_t - self.config.l_max
        idx = np.arange(start, start + self.config.window_length) % self._capacity
        return self._buffer[idx], start

    # ------------------------------------------------------------------ Algorithm 1
    def _decide(self, cp: ChangePoint, now: int) -> list[Event]:
        c = self.config
        self.stats["windows"] += 1
        data, start = self._window(int(cp.t))  # line 4
        t = int(cp.t)
        events: list[Event] = []
        # both memories are matched against the same window: its spectra are computed once
        spectrum = _WindowSpectrum(data) if len(self._lm) or len(self._sm) else None
        lm = match_pattern(data, self._lm.as_list(), level=c.match_level, ties=c.match_ties,
                           stretches=c.match_stretches, around=self._around(), spectrum=spectrum)
        sm = None
        if c.memory_order == "joint" and lm.concept is not None:
            # both memories tested; the better of their two winners (distance relative to mu)
            sm = match_pattern(data, self._sm.as_list(), level=c.match_level,
                               ties=c.match_ties, stretches=c.match_stretches,
                               around=self._around(), spectrum=spectrum)
            if sm.concept is None or _relative(lm) <= _relative(sm):
                sm = None
        if lm.concept is not None and sm is None:  # lines 5-6
            events.extend(self._accommodate(lm, data, start, t, now, "long"))
            return events
        if sm is None:
            sm = match_pattern(data, self._sm.as_list(), level=c.match_level,
                               ties=c.match_ties, stretches=c.match_stretches,
                               around=self._around(), spectrum=spectrum)
        if sm.concept is not None:  # lines 8-9
            events.extend(self._accommodate(sm, data, start, t, now, "short"))
            concept = sm.concept
            if self.enabled and concept.n > c.n_min:  # lines 10-12
                self.stats["promotions"] += 1
                events.append(Promotion(t=t, decided=now, concept_id=concept.id, n=concept.n))
                events.extend(self._to_long_term(concept, t, now))
            return events
        if not self.enabled:
            return events
        window = Window.cut(data, start, t, w_hat=c.w_hat, flat_tol=c.flat_tol,
                            trivial=c.trivial)
        events.extend(self._discover(window, t, now))  # lines 13-18
        return events

    def _around(self) -> tuple[int, int] | None:
        """Return the change point's neighbourhood a match must overlap (``locality="change"``)."""
        c = self.config
        if c.locality != "change":
            return None
        return c.l_max - c.w_hat, c.l_max + c.w_hat

    def _seed_span(self) -> tuple[int, int] | None:
        """Return where a CMD seed may start in the new window (``locality="change"``)."""
        c = self.config
        if c.locality != "change":
            return None
        return c.l_max - c.l_min, c.l_max + c.l_min

    def _accommodate(self, result: MatchResult, data, start, t, now, memory) -> list[Event]:
        """Accommodate a match (Eqs. 4-10); keep its exemplar and context; maybe grow."""
        concept, cand = result.concept, result.candidate
        occ = (start + cand.offset, start + cand.offset + cand.length)
        repeat = not self.config.count_repeats and any(
            _seen(other, occ) for other in (*self._lm, *self._sm)
        )
        self.stats[f"matches_{memory}"] += 1
        self.stats["ambiguous"] += int(result.ambiguous)
        self.stats["repeats"] += int(repeat)
        if not repeat:  # Eqs. 4-10
            instance = data[cand.offset : cand.offset + cand.length, list(concept.dims)]
            # a stretched match is resampled back to the concept's length (Eq. 9 needs it)
            instance = resample(instance, concept.length)
            concept.accommodate(instance, occurrence=occ)
            if cand.p_value >= self.config.exemplar_level:
                self._add_exemplar(concept, data, start, cand.offset, cand.offset + cand.length)
            self._keep_context(concept, data, cand.offset, cand.offset + cand.length)
        events: list[Event] = [Match(
            t=t, decided=now, concept_id=concept.id, memory=memory, p_value=cand.p_value,
            offset=cand.offset, start=occ[0], stop=occ[1], distance=cand.distance,
            n_accepted=result.n_accepted, repeat=repeat,
        )]
        if not repeat and self.enabled and self.config.grow:
            events.extend(self._grow(concept, t, now, memory))
        if not repeat and self.enabled and self.config.split:
            events.extend(self._split(concept, t, now, memory))
        return events

    def _split(self, concept: Concept, t: int, now: int, memory: str) -> list[Event]:
        """Split a concept whose exemplars differ on a sensor it does not hold (`smcl.split`)."""
        c = self.config
        plan = plan_split(concept, c.n_sensors, active=c.split_active, still=c.split_still,
                          min_group=c.split_min, depth=c.split_depth)
        if plan is None:
            return []
        child = split(concept, plan, new_id=self._next_id, born=t, mu=c.split_mu)
        self._next_id += 1
        self.stats["splits"] += 1
        events: list[Event] = [Split(t=t, decided=now, concept_id=concept.id, new_id=child.id,
                                     memory=memory, sensor=plan.sensor, dims=plan.dims,
                                     moved=len(plan.leaving))]
        evicted = (self._lm if memory == "long" else self._sm).add(child)
        if evicted is not None:
            events.append(Eviction(t=t, decided=now, memory=memory, item=evicted.id))
        return events

    def _keep_context(self, concept: Concept, data: np.ndarray, i0: int, i1: int) -> None:
        """Keep ``data[i0:i1]`` with ``grow_margin`` samples each side, on the concept's dims."""
        c = self.config
        if not c.grow:
            return
        lo, hi = max(0, i0 - c.grow_margin), min(data.shape[0], i1 + c.grow_margin)
        concept.add_context(data[lo:hi, list(concept.dims)], (i0 - lo, i1 - lo),
                            c.grow_instances)

    def _grow(self, concept: Concept, t: int, now: int, memory: str) -> list[Event]:
        """Grow a concept where its recent instances agree past its ends (`smcl.growth`)."""
        c = self.config
        before = concept.length
        left, right = grow(concept, c.n_sensors, w_hat=c.w_hat, tolerance=c.grow_tolerance,
                           agree=c.grow_agree, margin=c.grow_margin, l_max=c.l_max,
                           min_instances=c.grow_min, cap=c.grow_cap)
        if not (left or right):
            return []
        self.stats["growths"] += 1
        return [Growth(t=t, decided=now, concept_id=concept.id, memory=memory, left=left,
                       right=right, length=concept.length, before=before)]

    def _add_exemplar(self, concept: Concept, data: np.ndarray, start: int, i0: int,
                      i1: int) -> None:
        """Keep ``data[i0:i1]`` (`data` from stream index `start`) as an exemplar of `concept`.

        It is kept with ``exemplar_margin`` samples each side, as far as `data` reaches, and
        with its place in the stream.
        """
        m = self.config.exemplar_margin
        lo = max(0, i0 - m)
        concept.add_exemplar(data[lo:min(data.shape[0], i1 + m)], self.config.exemplars,
                             start=start + lo, span=(start + i0, start + i1))

    def _explained(self, occ: tuple[int, int], dims: tuple[int, ...]) -> bool:
        """Whether a stretch of the stream already belongs to a concept of LM or SM.

        With ``explained="dimensions"`` only a concept holding every one of `dims` (the new
        motif's moving dimensions) counts.
        """
        concepts = (*self._lm, *self._sm)
        if self.config.explained == "dimensions":
            wanted = set(dims)
            concepts = tuple(c for c in concepts if wanted <= set(c.dims))
        return any(_seen(c, occ) for c in concepts)

    def _discover(self, window: Window, t: int, now: int) -> list[Event]:
        c = self.config
        self.stats["cmd_calls"] += 1
        result = constrained_motif_discovery(  # line 14
            self._w.as_list(), window, n_sensors=c.n_sensors, l_min=c.l_min, l_max=c.l_max,
            w_hat=c.w_hat, zeta=c.zeta, all_windows=c.cmd_all_windows, extension=c.extension,
            combine=c.combine, max_seeds=c.max_seeds, metric=c.cmd_metric,
            scale_quantile=c.scale_quantile,
            explained=None if c.explained == "none" else self._explained,
            seed_span=self._seed_span(),
            complete_motor=c.complete_motor,
        )
        self.stats["perceptual_dropped"] += result.dropped["perceptual"]
        self.stats["motor_dropped"] += result.dropped["motor"]
        self.stats["claimed_dropped"] += result.dropped["explained"]
        fresh = list(zip(result.motifs, result.partners, strict=True))
        events: list[Event] = []
        if fresh:  # Algorithm 2, lines 20-21
            for motif, partner in fresh:
                concept = motif_to_concept(motif, window, partner, id=self._next_id, born=t)
                self._add_exemplar(concept, window.data, window.start, motif.i0, motif.i1)
                self._add_exemplar(concept, partner.data, partner.start, motif.j0, motif.j1)
                self._keep_context(concept, window.data, motif.i0, motif.i1)
                self._keep_context(concept, partner.data, motif.j0, motif.j1)
                self._next_id += 1
                evicted = self._sm.add(concept)
                self.stats["discoveries"] += 1
                if evicted is not None:
                    events.append(Eviction(t=t, decided=now, memory="short", item=evicted.id))
                events.append(Discovery(
                    t=t, decided=now, concept_id=concept.id, dims=concept.dims,
                    length=concept.length, occurrences=tuple(concept.occurrences),
                    partner_t=partner.t,
                ))
            return events
        if self._w.full:  # lines 15-16
            old = self._w.remove_oldest()
            events.append(Eviction(t=t, decided=now, memory="working", item=old.t))
        self._w.add(window)  # lines 17-18
        events.append(FailedDiscovery(
            t=t, decided=now, perceptual=result.dropped["perceptual"],
            motor=result.dropped["motor"], compared=result.compared,
        ))
        return events


def _relative(result: MatchResult) -> float:
    """Return the winner's mean distance relative to its concept's mu (as ``match_pattern``)."""
    return result.candidate.distance / max(result.concept.mu, np.finfo(float).tiny)


def _seen(concept: Concept, occ: tuple[int, int]) -> bool:
    """Whether `occ` overlaps an instance of `concept` (``smcl.motif.SAME_STRETCH``)."""
    return any(same_instance(occ, o) for o in concept.occurrences)


def _require_count(name: str, value, least: int) -> None:
    """Raise `InputError` naming `name` unless `value` is an integer (not a bool) >= `least`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise InputError(f"{name} must be an integer >= {least}, got {value!r}")
