"""The paper's 50-session experiment: learn in one session of ten, recognise in the other nine.

Protocol (paper, "Proof-of-Concept Experiment"): 50 sessions, each with 25 fresh random objects;
the learner is enabled in sessions 1, 11, 21, 31 and 41, and only the learned concepts run in the
other 45. The paper does not give a session length (we default to 10 simulated minutes) nor say
whether long-term memory persists across learning sessions; ``memory`` chooses:

``"lifelong"`` (default)
    One learner carries its memories through all learning sessions; each block is evaluated with
    the long-term memory as it stands after its learning session. The paper's wording: the
    learner "was activated (by setting its enable port to one) only once every ten sessions",
    one robot whose learner is switched on and off. Each concept is counted in the table row of
    the session that learned it; ``basic_learned`` counts the basic concepts the memory holds.
``"blocks"``
    Every learning session starts a block of ``learn_every`` sessions with a fresh learner; its
    long-term concepts serve the evaluation sessions of its block: each row then measures one
    session's learning from nothing.

In learning sessions the robot runs Avoid and Wander only, so that what it learns from is the
fixed behaviors' interaction; in evaluation sessions every long-term concept also runs as a
behavior (``smcl.concept_behavior``) and the one recognising (`recognise`: the most active one,
its near-ties broken by the distance over the last 2 s and 4 s, then by a prior by instance
count) is compared with the nearest thing.

Ground truth (types, ids, distances) is collected by an observer for scoring only; the learner
and the behaviors get nothing but the sensorimotor vector.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import json
import math
import os
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field

import numpy as np

from app.behaviors import Avoid, Wander
from app.scoring import (
    CORNER_STEPS,
    LABEL_VOTES,
    TYPES,
    Recognition,
    categorise,
    interactions,
    score_concept,
)
from app.session import Session
from app.world import WorldConfig
from smcl.concept_behavior import (
    MODELS,
    TIE_BREAKS,
    TRIGGERS,
    ConceptBehavior,
    ConceptBehaviorConfig,
    distance_of,
    recognise,
)
from smcl.config import EXPLAINED_RULES, SPLIT_MU_RULES, LearnerConfig
from smcl.distance import one_blas_thread
from smcl.errors import ConfigError
from smcl.learner import ConceptLearner
from smcl.subsumption import find_parts, merge_subsumed

#: The paper's figures, printed beside ours.
PAPER = {"basic_learned": 4, "extra_per_session": 2 / 5, "partial_per_session": 2.2,
         "accuracy": 0.837}

MEMORY_MODES = ("blocks", "lifelong")


@dataclass(frozen=True)
class ExperimentConfig:
    """Every number of the protocol.

    Parameters
    ----------
    sessions : int
        Number of sessions (paper: 50).
    learn_every : int
        The learner is enabled in sessions 1, 1 + learn_every, ... (paper: 10).
    minutes : float
        Simulated minutes per session (not in the paper; default 10).
    learn_minutes : float or None
        Simulated minutes of each learning session; None (default): `minutes`, like the others.
    first_learn_minutes : float or None
        Simulated minutes of the first learning session alone (session 1, where long-term
        memory starts empty); None (default): `learning_minutes`, like the other learning
        sessions.
    seed : int
        Seeds every session (session i's world and behaviors use ``session_seed(seed, i)``).
    memory : {"blocks", "lifelong"}
        Whether long-term memory persists across learning sessions; see the module docstring.
    merge_partials : bool
        Fold every long-term concept that is part of a longer one into it before evaluation
        (``smcl.subsumption``; ours, aimed at the paper's open problem). False (default, the
        paper's): every long-term concept acts as a behavior. Measured in docs/experiment.md:
        the fold lowers how often a partial beats its full concept, and accuracy with it.
    part_ratio : float or None
        With `merge_partials`: a concept is folded into a longer one only if it is at most this
        share of its length (`smcl.subsumption.find_subsumed`); None (default): any shorter one.
    defer_parts : bool
        Before evaluation, find which long-term concepts are *parts* of longer ones, on their
        exemplars (`smcl.subsumption.find_parts`, no ground truth), and make each part's
        behavior defer to its wholes' (`ConceptBehavior.defer_to`): a whole takes its parts'
        evidence, so a part is never more active than a whole of it (ours, aimed at the paper's
        open problem). False (default): every concept behavior competes on its own, the paper's
        reading. Measured in docs/experiment.md.
    containment, defer_length : float
        With `defer_parts` or `consolidate_skip_parts`: `find_parts`'s ``containment`` (how
        much worse than among its own exemplars a part may fit in its whole's; default 0.7)
        and ``length_ratio`` (a part is at most this share of its whole's length; default 0.9).
    adapt : bool
        Evaluation sessions run a learner too, disabled (``enabled = False``: detection and
        matching, no discovery or promotion), over a copy of the session's concepts, so that
        matches accommodate them and add exemplars the concept behaviors then use. False
        (default): the concepts stay as learned. Issue #4 reads the paper's evaluation sessions
        as the disabled learner; the paper's "only the concepts acting" as none at all.
    corner_steps : int
        Scoring only: how many steps at a corner make a stretch a corner's (`app.scoring`,
        corner passages; default 20 = 1 s). 0 is the reading before: every step its own type.
    label_vote : {"steps", "occurrences"}
        Scoring only: how a concept's occurrences vote for its label (`app.scoring.score_concept`):
        each with its in-range steps (default), or one vote each for its majority type.
    consolidate : int
        When a learning session ends, every short-term concept with at least this many
        instances moves to long-term memory (`ConceptLearner.consolidate`; ours). Default 2:
        all of them (a concept is born with two). 0: none, the paper's (a concept reaches
        long-term memory only by the match that takes it past ``n_min``). Measured in
        docs/experiment.md ("Consolidation").
    consolidate_length : int
        With `consolidate`: only short-term concepts at least this many samples long move
        (0, default: any length).
    consolidate_skip_parts : bool
        With `consolidate`: a short-term concept that is a part of a long-term one
        (`smcl.subsumption.find_parts` with `containment` and `defer_length`, wholes from
        long-term memory only; no ground truth) stays in short-term memory: long-term memory
        already holds its pattern. False (default): parts move too. Measured in
        docs/experiment.md.
    save_dir : str or None
        Where to write one rerun recording per session (``session-NN.rrd``); None: none.
    workers : int
        Processes for independent sessions (default: the machine's cores, at most 2 here).
    learner : LearnerConfig
        The learner; by default ``LearnerConfig(split=True)``: the protocol's concepts split
        (`smcl.split`, since session 25), the learner of ``smcl run`` and ``smcl learn`` does not.
    behavior : ConceptBehaviorConfig
    world : WorldConfig or None
    """

    sessions: int = 50
    learn_every: int = 10
    minutes: float = 10.0
    learn_minutes: float | None = None
    first_learn_minutes: float | None = None
    seed: int = 0
    memory: str = "lifelong"
    merge_partials: bool = False
    part_ratio: float | None = None
    defer_parts: bool = False
    containment: float = 0.7
    defer_length: float = 0.9
    adapt: bool = False
    corner_steps: int = CORNER_STEPS
    label_vote: str = "steps"
    consolidate: int = 2
    consolidate_length: int = 0
    consolidate_skip_parts: bool = False
    save_dir: str | None = None
    workers: int = field(default_factory=lambda: max(1, min(2, os.cpu_count() or 1)))
    learner: LearnerConfig = field(default_factory=lambda: LearnerConfig(split=True))
    behavior: ConceptBehaviorConfig = field(default_factory=ConceptBehaviorConfig)
    world: WorldConfig | None = None

    def __post_init__(self) -> None:
        """Reject protocols that cannot run."""
        for name in ("sessions", "learn_every", "workers"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {self.seed!r}")
        if not (isinstance(self.minutes, (int, float)) and math.isfinite(self.minutes)
                and self.minutes > 0):
            raise ConfigError(f"minutes must be a positive number, got {self.minutes!r}")
        for name in ("learn_minutes", "first_learn_minutes"):
            value = getattr(self, name)
            if value is not None and not (
                    isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number or None, got {value!r}")
        if (isinstance(self.corner_steps, bool) or not isinstance(self.corner_steps, int)
                or self.corner_steps < 0):
            raise ConfigError(f"corner_steps must be an integer >= 0, got {self.corner_steps!r}")
        if (isinstance(self.consolidate, bool) or not isinstance(self.consolidate, int)
                or self.consolidate < 0):
            raise ConfigError(f"consolidate must be an integer >= 0 (0: none), got "
                              f"{self.consolidate!r}")
        if (isinstance(self.consolidate_length, bool)
                or not isinstance(self.consolidate_length, int) or self.consolidate_length < 0):
            raise ConfigError(f"consolidate_length must be an integer >= 0 (0: any), got "
                              f"{self.consolidate_length!r}")
        if self.label_vote not in LABEL_VOTES:
            raise ConfigError(f"label_vote must be one of {LABEL_VOTES}, got "
                              f"{self.label_vote!r}")
        if self.memory not in MEMORY_MODES:
            raise ConfigError(f"memory must be one of {MEMORY_MODES}, got {self.memory!r}")
        if self.part_ratio is not None and (
                isinstance(self.part_ratio, bool) or not isinstance(self.part_ratio, (int, float))
                or not 0 < self.part_ratio <= 1):
            raise ConfigError(
                f"part_ratio must be a number in (0, 1] or None, got {self.part_ratio!r}")
        if not isinstance(self.defer_parts, bool):
            raise ConfigError(f"defer_parts must be True or False, got {self.defer_parts!r}")
        for name, top in (("containment", None), ("defer_length", 1.0)):
            v = getattr(self, name)
            if (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                    or v <= 0 or (top is not None and v > top)):
                bound = "in (0, 1]" if top is not None else "> 0"
                raise ConfigError(f"{name} must be a finite number {bound}, got {v!r}")

    @property
    def learning_minutes(self) -> float:
        """Simulated minutes of a learning session (`learn_minutes`, else `minutes`)."""
        return self.learn_minutes if self.learn_minutes is not None else self.minutes

    def minutes_of(self, session: int) -> float:
        """Return the simulated minutes of learning session `session` (the first may differ)."""
        if session == 1 and self.first_learn_minutes is not None:
            return self.first_learn_minutes
        return self.learning_minutes

    @property
    def learning_sessions(self) -> list[int]:
        """1-based numbers of the sessions with the learner enabled."""
        return list(range(1, self.sessions + 1, self.learn_every))

    def block_of(self, session: int) -> int:
        """Return the learning session whose concepts serve `session` (1-based)."""
        return ((session - 1) // self.learn_every) * self.learn_every + 1


def session_seed(seed: int, session: int) -> int:
    """Seed of one session, independent across sessions and experiment seeds."""
    return int(np.random.SeedSequence([seed, session]).generate_state(1)[0])


class TruthLog:
    """Observer that keeps the ground truth of every step (for scoring only)."""

    def __init__(self) -> None:
        self.kinds: list[str] = []
        self.things: list[int] = []

    def on_reset(self, session) -> None:  # noqa: D102
        pass

    def on_step(self, session, record, events) -> None:  # noqa: D102
        self.kinds.append(record.info["nearest_type"])
        self.things.append(int(record.info["nearest_id"]))

    def on_close(self, session) -> None:  # noqa: D102
        pass

    @property
    def in_range(self) -> np.ndarray:
        """Whether a thing was within sensing range, per step."""
        return np.array([k != "none" for k in self.kinds], dtype=bool)


class RecognitionLog:
    """Observer that tallies recognition: the recognised concept's label vs the nearest thing.

    Parameters
    ----------
    labels : dict
        Concept behavior name -> label (from scoring the learning session).
    categories : dict
        Concept behavior name -> category (basic, partial, ...), to measure how often a partial
        concept beats the full concept of its own label.
    floor : float
        A concept counts as active above this (Wander's activation).
    behaviors : list of ConceptBehavior
        The session's concept behaviors; the one recognising is chosen by
        `smcl.concept_behavior.recognise` (the most active one when their ``prior`` is 0 and
        their ``lookback`` is ``()``).

    Attributes
    ----------
    last : tuple or None
        ``(nearest thing's type, recognising behavior)`` of the latest step if it was scored,
        else None (for observers that look closer at the scored steps).
    """

    def __init__(self, labels: dict[str, str], categories: dict[str, str], floor: float,
                 behaviors) -> None:
        self.labels, self.categories, self.floor = labels, categories, floor
        self.behaviors = [b for b in behaviors if b.name in labels]
        self._tie = self.behaviors[0].config.tie if self.behaviors else 0.0
        self.tally = Recognition()
        self.partial_over_full = 0   # steps where a partial won while its basic was active
        self.contested = 0           # steps where a partial and its basic were both active
        self.partial_higher = 0      # contested steps where a partial's activation was higher
        self.partial_clear = 0       # ... and not tied with it by the recognition rule
        self.last = None             # (nearest type, recognising behavior) of a scored step

    def on_reset(self, session) -> None:  # noqa: D102
        pass

    def on_close(self, session) -> None:  # noqa: D102
        pass

    def on_step(self, session, record, events) -> None:  # noqa: D102
        self.last = None
        truth = record.info["nearest_type"]
        if truth == "none":
            return
        winner = recognise(self.behaviors, self.floor)
        if winner is None:
            return
        self.last = (truth, winner)
        label = self.labels[winner.name]
        self.tally.add(truth, label)
        active = [b for b in self.behaviors if b.activation > self.floor
                  and self.labels[b.name] == label]
        basics = [b.activation for b in active if self.categories.get(b.name) == "basic"]
        partials = [b.activation for b in active if self.categories.get(b.name) == "partial"]
        if basics and partials:
            self.contested += 1
            self.partial_over_full += self.categories.get(winner.name) == "partial"
            part, full = max(partials), max(basics)
            # the paper's open problem itself: a partial more active than every full one
            self.partial_higher += part > full
            # ... and outside the rule's tie: its distance the least by more than `tie`, so the
            # lookback never compares it with the full one
            self.partial_clear += distance_of(part) < distance_of(full) - self._tie


# ---------------------------------------------------------------------- one session each
class _SessionRecording:
    """A rerun recording of one session under ``save_dir`` (or nothing when it is None)."""

    def __init__(self, cfg: ExperimentConfig, session: int) -> None:
        self.rec = None
        self.observers: list = []
        if cfg.save_dir is None:
            return
        import rerun as rr

        from app.blueprint import default_blueprint
        from app.recording import FILE_FLUSH_SECONDS, Recorder

        os.makedirs(cfg.save_dir, exist_ok=True)
        self.path = os.path.join(cfg.save_dir, f"session-{session:02d}.rrd")
        self.rec = rr.RecordingStream("smcl", recording_id=f"experiment-{cfg.seed}-{session}")
        self.rec.save(self.path, default_blueprint=default_blueprint())
        self.observers = [Recorder(self.rec, session_index=session,
                                   flush_seconds=FILE_FLUSH_SECONDS)]

    def close(self) -> None:
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()



def _learn(cfg: ExperimentConfig, session: int, learner: ConceptLearner | None = None,
           truth: TruthLog | None = None, observers=()):
    """Run one learning session; return the learner, the truth so far, a summary, the scores.

    `observers` watch the session beside the truth log and the recording (e.g. a benchmark
    keeping the stream).

    A lifelong learner's sample indices continue across sessions, so its truth log does too.
    """
    learner = learner if learner is not None else ConceptLearner(cfg.learner)
    truth = truth if truth is not None else TruthLog()
    if learner.t != len(truth.kinds):
        raise ConfigError("the truth log must cover exactly the samples the learner has seen")
    learner.enabled = True
    first = len(truth.kinds)
    recording = _SessionRecording(cfg, session)
    try:
        with Session(cfg.world, seed=session_seed(cfg.seed, session), learner=learner,
                     behaviors=[Avoid(), Wander()],
                     observers=[truth, *recording.observers, *observers]) as s:
            summary = s.run(minutes=cfg.minutes_of(session))
            if cfg.consolidate:  # learning stops: what short-term memory holds may move on
                s.notify(learner.consolidate(cfg.consolidate, cfg.consolidate_length,
                                             exclude=_held_parts(cfg, learner)))
    finally:
        recording.close()
    met = interactions(truth.kinds[first:], truth.things[first:], truth.in_range[first:],
                       corner_steps=cfg.corner_steps)
    summary["met"] = {k: sum(i.kind == k for i in met) for k in TYPES}
    return learner, truth, summary, score_long_term(learner, truth, cfg.corner_steps,
                                                    cfg.label_vote)


def _held_parts(cfg: ExperimentConfig, learner: ConceptLearner) -> set[int]:
    """Ids of the short-term concepts that are parts of long-term ones, if the config skips them.

    The learner's own memories alone (`smcl.subsumption.find_parts`): no ground truth.
    """
    if not cfg.consolidate_skip_parts:
        return set()
    short, long = list(learner.short_term), list(learner.long_term)
    return set(find_parts(short + long, cfg.learner.n_sensors, containment=cfg.containment,
                          length_ratio=cfg.defer_length, parts={c.id for c in short},
                          wholes={c.id for c in long}))


def score_long_term(learner: ConceptLearner, truth: TruthLog,
                    corner_steps: int = CORNER_STEPS, label_vote: str = "steps") -> list:
    """Label and categorise the learner's long-term concepts against the truth of its stream."""
    return score_concepts(learner.long_term, truth, corner_steps, label_vote)


def score_concepts(concepts, truth: TruthLog, corner_steps: int = CORNER_STEPS,
                   label_vote: str = "steps") -> list:
    """Label and categorise concepts against the truth of the stream they were learned from."""
    kinds, in_range = truth.kinds, truth.in_range
    inters = interactions(kinds, truth.things, in_range, corner_steps=corner_steps)
    return categorise([
        score_concept(c.id, c.occurrences, kinds, in_range, inters, n=c.n, length=c.length,
                      corner_steps=corner_steps, vote=label_vote)
        for c in concepts
    ])


@dataclass
class Learned:
    """What one learning session leaves: the concepts that will act, and how they score.

    ``raw_*`` are the long-term memory as learned; ``concepts`` / ``scores`` what evaluation uses
    (the same unless ``merge_partials`` folded parts into wholes, listed in ``merged``).
    ``parts`` maps each concept that defers to wholes (``defer_parts``) to their ids.
    """

    session: int
    concepts: list
    scores: list
    raw_concepts: list
    raw_scores: list
    merged: dict
    summary: dict
    parts: dict = field(default_factory=dict)


def _outcome(cfg: ExperimentConfig, session: int, learner: ConceptLearner, truth: TruthLog,
             summary: dict, scores: list) -> Learned:
    # a snapshot: a lifelong learner goes on accommodating its live concepts
    raw = copy.deepcopy(learner.long_term)
    concepts, merged = raw, {}
    if cfg.merge_partials:
        lc = cfg.learner
        concepts, merged = merge_subsumed(raw, n_dims=lc.n_dims, level=lc.match_level,
                                          stretches=lc.match_stretches,
                                          part_ratio=cfg.part_ratio)
    used = score_concepts(concepts, truth, cfg.corner_steps, cfg.label_vote) if merged else scores
    parts = (find_parts(concepts, cfg.learner.n_sensors, containment=cfg.containment,
                        length_ratio=cfg.defer_length) if cfg.defer_parts else {})
    return Learned(session, concepts, used, raw, scores, merged, summary, parts)


def _evaluate(args) -> dict:
    """Run one evaluation session with the given concepts as behaviors; return its tally."""
    cfg, session, concepts, labels, categories, parts = args
    n_s, n_m = cfg.learner.n_sensors, cfg.learner.n_motors
    learner = None
    if cfg.adapt:  # the session's own copy: sessions stay independent of each other
        concepts = copy.deepcopy(list(concepts))
        learner = ConceptLearner(cfg.learner)
        learner.load_long_term(concepts)
        learner.enabled = False
    concept_behaviors = [ConceptBehavior(c, n_s, n_m, cfg.behavior) for c in concepts]
    by_id = {c.id: b for c, b in zip(concepts, concept_behaviors, strict=True)}
    for part, wholes in parts.items():
        by_id[part].defer_to(*(by_id[w] for w in wholes))
    wander = Wander()
    log = RecognitionLog(labels, categories, floor=wander.activation,
                        behaviors=concept_behaviors)
    recording = _SessionRecording(cfg, session)
    try:
        with Session(cfg.world, seed=session_seed(cfg.seed, session), learner=learner,
                     behaviors=[Avoid(), wander, *concept_behaviors],
                     observers=[log, *recording.observers]) as s:
            summary = s.run(minutes=cfg.minutes)
    finally:
        recording.close()
    return {"session": session, "tally": log.tally, "partial_over_full": log.partial_over_full,
            "contested": log.contested, "partial_higher": log.partial_higher,
            "partial_clear": log.partial_clear,
            "sim_seconds": summary["sim_seconds"],
            "winners": summary["winners"]}


# ---------------------------------------------------------------------- the protocol
def _one_blas_thread_for_good() -> None:
    """Worker initializer: numpy's OpenBLAS on one thread for the life of the process.

    With the default (one thread per core) each of the two workers' BLAS calls spins threads on
    both cores, and two processes at once ran 3.6 times slower each than one alone (session 10's
    machine, a 300 x 300 product loop); on one thread each they run at full speed side by side.
    """
    one_blas_thread().__enter__()


class _Progress:
    """The protocol's progress bar on stderr, one update per session finished.

    Learning sessions report from the main process; evaluation sessions from the pool's
    callbacks, as each finishes, while the main process may still be learning (a lock keeps
    the two apart). On a terminal the bar redraws in place; otherwise (a log, a pipe) every
    update is a line of its own.
    """

    WIDTH = 30

    def __init__(self, total: int, t0: float, enabled: bool = True) -> None:
        self.total, self.t0, self.enabled = total, t0, enabled
        self.done = 0
        self._lock = threading.Lock()

    def __call__(self, what: str) -> None:
        with self._lock:
            self.done += 1
            if not self.enabled:
                return
            filled = int(self.WIDTH * self.done / self.total)
            line = (f"[{'#' * filled}{'.' * (self.WIDTH - filled)}] {self.done}/{self.total} "
                    f"sessions {time.perf_counter() - self.t0:6.1f}s {what:<28}")
            tty = sys.stderr.isatty()
            sys.stderr.write(f"\r{line}" if tty else f"{line.rstrip()}\n")
            if tty and self.done == self.total:
                sys.stderr.write("\n")
            sys.stderr.flush()

    def evaluated(self, future) -> None:
        """Report a finished evaluation session (a `Future` callback; errors surface later)."""
        if not future.cancelled() and future.exception() is None:
            self(f"evaluated session {future.result()['session']}")


def run_experiment(cfg: ExperimentConfig, *, progress: bool = True, save_concepts_dir=None,
                   stop=None) -> dict:
    """Run the whole protocol and return the JSON-ready result.

    Parameters
    ----------
    cfg : ExperimentConfig
        The protocol.
    progress : bool
        Draw a progress bar on stderr.
    save_concepts_dir : path-like, optional
        Where each learning session saves its long-term memory (``session-NN.npz``).
    stop : callable, optional
        Asked between sessions (each learning session done, each evaluation collected); a
        true answer (e.g. the name of a signal) stops the run with KeyboardInterrupt. ``smcl
        experiment`` passes the signal its handler recorded, in case the KeyboardInterrupt
        the handler raised was swallowed (`app.cli._interruptible`).

    Returns
    -------
    dict
        ``protocol``, ``learning_sessions`` (session, basic_learned, partial, extra, duplicate,
        concepts), ``recognition`` (accuracy, confusion, samples, per block), ``partial_over_full``,
        ``paper``, ``sim_seconds``, ``wall_seconds``.
    """
    t0 = time.perf_counter()
    report = _Progress(cfg.sessions, t0, enabled=progress)
    learned: dict[int, Learned] = {}
    sim_seconds = 0.0
    learning = cfg.learning_sessions
    pool = (ProcessPoolExecutor(cfg.workers, initializer=_one_blas_thread_for_good)
            if cfg.workers > 1 else None)
    # the learning chain runs here beside the workers: one BLAS thread here too
    parallel = one_blas_thread() if pool is not None else contextlib.nullcontext()
    with parallel:
        try:
            if cfg.memory == "blocks" and pool is not None:
                results = pool.map(_learn_block_start, [(cfg, s) for s in learning])
            else:
                results = _learn_chain(cfg, learning)
            jobs, futures = [], []

            def check() -> None:
                why = stop() if stop is not None else None
                if why:
                    raise KeyboardInterrupt(why)

            for outcome in results:
                check()
                session = outcome.session
                learned[session] = outcome
                sim_seconds += outcome.summary["sim_seconds"]
                report(f"learned in session {session}")
                if save_concepts_dir is not None:
                    from smcl.persistence import save_concepts

                    save_concepts(os.path.join(save_concepts_dir, f"session-{session:02d}.npz"),
                                  outcome.raw_concepts, config=cfg.learner,
                                  extra={"session": session, "seed": cfg.seed})
                # the block's evaluation sessions can start now, while the next block learns
                labels = {f"concept-{s.id}": s.label for s in outcome.scores}
                categories = {f"concept-{s.id}": s.category for s in outcome.scores}
                block = [(cfg, e, outcome.concepts, labels, categories, outcome.parts)
                         for e in range(session + 1,
                                        min(session + cfg.learn_every, cfg.sessions + 1))]
                if pool is not None:
                    for job in block:
                        futures.append(pool.submit(_evaluate, job))  # may fork a worker
                        futures[-1].add_done_callback(report.evaluated)
                        check()
                else:
                    jobs += block
            evals = (f.result() for f in as_completed(futures)) if pool is not None else map(
                _evaluate, jobs)
            recognition, per_block = Recognition(), {}
            partial_over_full = contested = partial_higher = partial_clear = 0
            check()
            for r in evals:
                check()
                recognition.merge(r["tally"])
                per_block.setdefault(cfg.block_of(r["session"]), Recognition()).merge(r["tally"])
                partial_over_full += r["partial_over_full"]
                contested += r["contested"]
                partial_higher += r["partial_higher"]
                partial_clear += r["partial_clear"]
                sim_seconds += r["sim_seconds"]
                if pool is None:
                    report(f"evaluated session {r['session']}")
        finally:
            if pool is not None:
                # an interrupt (or an error) cancels the sessions not started yet; without it
                # the pool would run every one of them before the run could end
                pool.shutdown(cancel_futures=True)
    rows = learning_rows(cfg, learned)
    rec = recognition.as_dict()
    rec["per_block"] = {str(b): t.as_dict()["accuracy"] for b, t in sorted(per_block.items())}
    return {
        "protocol": {"sessions": cfg.sessions, "learn_every": cfg.learn_every,
                     "minutes": cfg.minutes, "learn_minutes": cfg.learning_minutes,
                     "first_learn_minutes": cfg.minutes_of(1),
                     "seed": cfg.seed, "memory": cfg.memory,
                     "merge_partials": cfg.merge_partials, "part_ratio": cfg.part_ratio,
                     "defer_parts": cfg.defer_parts, "containment": cfg.containment,
                     "defer_length": cfg.defer_length,
                     "adapt": cfg.adapt,
                     "horizon": cfg.behavior.horizon,
                     "trigger": cfg.behavior.trigger, "track_length": cfg.behavior.track_length,
                     "scale_quantile": cfg.learner.scale_quantile, "model": cfg.behavior.model,
                     "prior": cfg.behavior.prior, "lookback": list(cfg.behavior.lookback),
                     "tie": cfg.behavior.tie, "tie_break": cfg.behavior.tie_break,
                     "share_margin": cfg.behavior.share_margin,
                     "velocity": cfg.behavior.velocity,
                     "exemplars": cfg.learner.exemplars,
                     "working_memory": cfg.learner.working_memory_size,
                     "memory_order": cfg.learner.memory_order,
                     "explained": cfg.learner.explained,
                     "split": cfg.learner.split, "split_min": cfg.learner.split_min,
                     "split_depth": cfg.learner.split_depth,
                     "split_mu": cfg.learner.split_mu,
                     "split_active": cfg.learner.split_active,
                     "exemplar_margin": cfg.learner.exemplar_margin, "grow": cfg.learner.grow,
                     "grow_min": cfg.learner.grow_min, "zeta": cfg.learner.zeta,
                     "alpha": cfg.learner.alpha, "l_min": cfg.learner.l_min,
                     "corner_steps": cfg.corner_steps, "label_vote": cfg.label_vote,
                     "consolidate": cfg.consolidate,
                     "consolidate_length": cfg.consolidate_length,
                     "consolidate_skip_parts": cfg.consolidate_skip_parts,
                     "workers": cfg.workers},
        "learning_sessions": rows,
        "recognition": rec,
        "partial_over_full": {"steps": partial_over_full, "contested_steps": contested,
                              "share": partial_over_full / contested if contested else None,
                              "higher_steps": partial_higher,
                              "higher_share": partial_higher / contested if contested else None,
                              "clear_steps": partial_clear,
                              "clear_share": partial_clear / contested if contested else None},
        "paper": PAPER,
        "sim_seconds": sim_seconds,
        "wall_seconds": time.perf_counter() - t0,
    }


def learning_rows(cfg: ExperimentConfig, learned: dict) -> list[dict]:
    """One table row per learning session (`Learned` by session number).

    ``basic_learned`` counts the types whose basic concept the long-term memory holds after the
    session; ``partial``, ``extra``, ``duplicate`` count the concepts the session added to it (with
    ``memory="lifelong"`` the memory keeps what earlier sessions learned, and each concept is
    counted once, in the session that learned it; ``held`` counts the whole memory).
    ``met`` counts the session's interactions per type (`app.scoring.interactions`, from the
    ground truth: what there was to learn from, for the reader; the learner never sees it).
    """
    rows = []
    held: set[int] = set()  # lifelong: the concepts earlier learning sessions left
    for session in cfg.learning_sessions:
        outcome = learned[session]
        if cfg.memory == "blocks":
            held = set()
        new = [s.id not in held for s in outcome.scores]
        cats = [s.category for s, fresh in zip(outcome.scores, new, strict=True) if fresh]
        raw_cats = [s.category for s in outcome.raw_scores if s.id not in held]
        basics = {s.label for s in outcome.scores if s.category == "basic"} & set(TYPES)
        all_cats = [s.category for s in outcome.scores]
        rows.append({
            "session": session,
            "basic_learned": len(basics),
            "basic_types": sorted(basics),
            "partial": cats.count("partial"),
            "extra": cats.count("extra"),
            "duplicate": cats.count("duplicate"),
            "unlabelled": cats.count("unlabelled"),
            "partial_before_merge": raw_cats.count("partial"),
            "held": {k: all_cats.count(k) for k in ("basic", "partial", "extra", "duplicate")},
            "met": dict(outcome.summary.get("met", {})),
            "merged": {str(k): v for k, v in sorted(outcome.merged.items())},
            "parts": {str(k): list(v) for k, v in sorted(outcome.parts.items())},
            # how the label-free parts line up with the scoring (for the reader)
            "parts_scored": _parts_scored(outcome),
            "concepts": [
                {"id": s.id, "label": s.label, "category": s.category, "purity": s.purity,
                 "coverage": s.coverage, "kind": c.kind, "n": c.n, "length": c.length,
                 "dims": list(c.dims), "new": fresh}
                for s, c, fresh in zip(outcome.scores, outcome.concepts, new, strict=True)
            ],
        })
        held |= {s.id for s in outcome.raw_scores}
    return rows


def _parts_scored(outcome: Learned) -> dict:
    """Count the deferring concepts the scoring calls partial, and those with another label.

    For the reader: how the label-free parts (`find_parts`) line up with the scoring.
    """
    score = {s.id: s for s in outcome.scores}
    return {"partial": sum(score[p].category == "partial" for p in outcome.parts),
            "other_label": sum(any(score[w].label != score[p].label for w in wholes)
                               for p, wholes in outcome.parts.items())}


def _learn_block_start(args) -> Learned:
    cfg, session = args
    learner, truth, summary, scores = _learn(cfg, session)
    return _outcome(cfg, session, learner, truth, summary, scores)


def _learn_chain(cfg: ExperimentConfig, learning: list[int]):
    """Learning sessions one after another (lifelong memory, or a single worker)."""
    learner = truth = None
    for session in learning:
        if cfg.memory == "blocks":
            learner = truth = None
        learner, truth, summary, scores = _learn(cfg, session, learner, truth)
        yield _outcome(cfg, session, learner, truth, summary, scores)


# ---------------------------------------------------------------------- the table
def _split_text(p: dict) -> str:
    """Return the protocol's split setting as the table header gives it."""
    if not p.get("split"):
        return "False"
    depth = f", depth {p['split_depth']}" if p.get("split_depth") else ""
    return (f"True (from {p['split_min']} exemplars a side, moving from "
            f"{p.get('split_active', 0.1):g}{depth}, mu from {p.get('split_mu', 'pairs')})")


def format_table(result: dict) -> str:
    """Render the result like the paper's table, beside the paper's figures."""
    p = result["protocol"]
    lines = [
        f"smcl experiment: {p['sessions']} sessions of {p['minutes']:g} simulated minutes, "
        f"learner in every {p['learn_every']}th"
        + (f" for {p['learn_minutes']:g} minutes"
           if p.get("learn_minutes", p["minutes"]) != p["minutes"] else "")
        + (f" ({p['first_learn_minutes']:g} the first)"
           if p.get("first_learn_minutes", p.get("learn_minutes", p["minutes"]))
           != p.get("learn_minutes", p["minutes"]) else "")
        + f" (memory: {p['memory']}, trigger: {p['trigger']}, "
        f"track length: {p.get('track_length')}, model: {p.get('model')}, exemplars: "
        f"{p.get('exemplars')} (margin {p.get('exemplar_margin')}), horizon: {p['horizon']}, "
        f"CMD d_x quantile: {p.get('scale_quantile')}"
        + (f", zeta {p['zeta']:g}, alpha {p['alpha']:g}, L_min {p['l_min']}" if "zeta" in p else "")
        + f", merge partials: {p['merge_partials']}"
        + (f" (part ratio {p['part_ratio']:g})" if p.get("part_ratio") is not None else "")
        + f", defer parts: {p.get('defer_parts', False)}"
        + (f" (containment {p['containment']:g}, length {p['defer_length']:g})"
           if p.get("defer_parts") else "")
        + ", "
        f"adapt: {p.get('adapt', False)}, grow: {p.get('grow', False)}"
        + (f" (from {p['grow_min']} instances)" if p.get("grow") and "grow_min" in p else "")
        + ", "
        f"prior: {p.get('prior', 0)}, lookback: {p.get('lookback', [])} (tie {p.get('tie', 0)}, "
        f"then {p.get('tie_break', 'count')}"
        + (f" past {p['share_margin']} samples of context"
           if p.get("share_margin") and p.get("tie_break") == "share" else "")
        + f"), velocity: {p.get('velocity', 0)}, "
        f"working memory: {p.get('working_memory', 10)}, "
        f"memory order: {p.get('memory_order', 'joint')}, "
        f"explained by: {p.get('explained', 'stretch')}, "
        f"split: {_split_text(p)}, "
        f"corner steps: {p.get('corner_steps', 0)}, "
        f"labels by: {p.get('label_vote', 'steps')}, "
        f"consolidate: {p.get('consolidate', 0) or 'no'}"
        + (f" (from {p['consolidate_length']} samples)"
           if p.get("consolidate") and p.get("consolidate_length") else "")
        + (" (not parts of long-term concepts)"
           if p.get("consolidate") and p.get("consolidate_skip_parts") else "")
        + f", seed {p['seed']})",
        "",
        f"{'learning session':>16} {'basic (of 4)':>13} {'extra':>6} {'partial':>8} "
        f"{'(unmerged)':>10} {'duplicate':>10} {'met cyl/cube/wall/corner':>25} "
        f"{'types learned'}",
    ]
    rows = result["learning_sessions"]
    for r in rows:
        met = r.get("met")
        met = "/".join(str(met.get(k, 0)) for k in TYPES) if met else "-"
        lines.append(f"{r['session']:>16} {r['basic_learned']:>13} {r['extra']:>6} "
                     f"{r['partial']:>8} {r['partial_before_merge']:>10} {r['duplicate']:>10} "
                     f"{met:>25} {', '.join(r['basic_types'])}")
    n = max(1, len(rows))
    acc = result["recognition"]["accuracy"]
    paper = result["paper"]
    all_four = sum(r["basic_learned"] == 4 for r in rows)
    lines += [
        "",
        f"{'':>24}{'smcl':>10}{'paper':>10}",
        f"{'sessions with all 4':>24}{f'{all_four}/{len(rows)}':>10}{'5/5':>10}",
        f"{'extra per session':>24}{sum(r['extra'] for r in rows) / n:>10.2f}"
        f"{paper['extra_per_session']:>10.2f}",
        f"{'partial per session':>24}{sum(r['partial'] for r in rows) / n:>10.2f}"
        f"{paper['partial_per_session']:>10.2f}",
        f"{'recognition accuracy':>24}"
        f"{(f'{100 * acc:.1f}%' if acc is not None else 'n/a'):>10}{'83.7%':>10}",
        f"{'recognition samples':>24}{result['recognition']['samples']:>10}",
        "",
        "confusion (rows: nearest thing, columns: recognising concept's label)",
    ]
    conf = result["recognition"]["confusion"]
    cols = sorted({c for row in conf.values() for c in row} | set(TYPES))
    lines.append(f"{'':>10}" + "".join(f"{c:>10}" for c in cols))
    for t in TYPES:
        row = conf.get(t, {})
        lines.append(f"{t:>10}" + "".join(f"{row.get(c, 0):>10}" for c in cols))
    if p.get("defer_parts"):
        deferring = [f"{len(r.get('parts', {}))} ({r['parts_scored']['partial']}, "
                     f"{r['parts_scored']['other_label']})" for r in rows]
        lines.append("\nparts deferring to a whole, per learning session (of them partial by "
                     "the scoring, with a whole of another label): " + ", ".join(deferring))
    pof = result["partial_over_full"]
    if pof["contested_steps"]:
        lines.append(f"\npartial concept recognised over its full concept in {pof['steps']} of "
                     f"{pof['contested_steps']} contested steps ({100 * pof['share']:.1f}%); "
                     f"more active than it in {pof['higher_steps']} "
                     f"({100 * pof['higher_share']:.1f}%), beyond the tie in "
                     f"{pof['clear_steps']} ({100 * pof['clear_share']:.1f}%)")
    lines.append(f"\nsimulated {result['sim_seconds'] / 60:.3g} min in "
                 f"{result['wall_seconds']:.1f} s wall")
    return "\n".join(lines)


def write_json(result: dict, path) -> None:
    """Write the result as JSON."""
    with open(path, "w") as fh:
        json.dump(result, fh, indent=2, default=_json_default)
        fh.write("\n")


def _json_default(value):
    if isinstance(value, (np.integer, np.floating)):
        return value.item()
    raise TypeError(f"cannot write a {type(value).__name__} as JSON")


# ---------------------------------------------------------------------- command line
def add_arguments(parser) -> None:
    """Add the protocol's flags to an argparse parser (``smcl experiment``)."""
    d = ExperimentConfig(workers=1)
    parser.add_argument("--sessions", type=int, default=d.sessions,
                        help=f"number of sessions (paper: {d.sessions})")
    parser.add_argument("--learn-every", type=int, default=d.learn_every,
                        help="the learner runs in sessions 1, 1+N, ... (paper: 10)")
    parser.add_argument("--minutes", type=float, default=d.minutes,
                        help="simulated minutes per session (not in the paper; default 10)")
    parser.add_argument("--learn-minutes", type=float, default=None,
                        help="simulated minutes of each learning session (default: --minutes)")
    parser.add_argument("--first-learn-minutes", type=float, default=None, metavar="M",
                        help="simulated minutes of the first learning session alone, where "
                             "long-term memory starts empty (default: --learn-minutes)")
    parser.add_argument("--seed", type=int, default=d.seed, help="experiment seed")
    parser.add_argument("--memory", choices=MEMORY_MODES, default=d.memory,
                        help="fresh learner per block of sessions, or one lifelong learner")
    parser.add_argument("--workers", type=int, default=None,
                        help="processes for independent sessions (default: up to 2 cores)")
    parser.add_argument("--trigger", choices=TRIGGERS, default=d.behavior.trigger,
                        help="when a concept behavior starts its replay (track: follow the "
                             "phase of the last --track-length samples)")
    parser.add_argument("--track-length", type=int, default=d.behavior.track_length,
                        help="samples a tracking concept behavior aligns at each step")
    parser.add_argument("--model", choices=MODELS, default=d.behavior.model,
                        help="what a tracking concept behavior aligns with: the concept's "
                             "exemplars on all sensors, or its center (the paper's concept)")
    parser.add_argument("--prior", type=float, default=d.behavior.prior,
                        help="weight of a concept's instance count in recognition: of the "
                             "concepts still tied after --lookback, the least d - prior * ln(n) "
                             "recognises (0 with --lookback none = the paper's most active "
                             "concept)")
    parser.add_argument("--lookback", type=_lookback,
                        default=",".join(map(str, d.behavior.lookback)) or "none",
                        help="recognition's tie-break: concepts tied within --tie over the last "
                             "track length are compared again over these multiples of it, in "
                             "turn, before the prior decides (comma-separated; 'none' = the "
                             "prior alone)")
    parser.add_argument("--tie", type=float, default=d.behavior.tie,
                        help="distances within this of the least count as tied in recognition")
    parser.add_argument("--tie-break", choices=TIE_BREAKS, default=d.behavior.tie_break,
                        help="recognition among concepts still tied after the lookback: the one "
                             "whose exemplars hold most stretches like the last second (share, "
                             "default), or the one met most often (count, the rule before)")
    parser.add_argument("--share-margin", type=int, default=d.behavior.share_margin,
                        metavar="N",
                        help="the share tie-break counts only stretches at least N samples from "
                             "their exemplar's ends: the instance, not its context (0 = all)")
    parser.add_argument("--velocity", type=float, default=d.behavior.velocity, metavar="W",
                        help="tracking on exemplars compares each sample's change as well as "
                             "its readings, weighted W (0 = readings alone)")
    parser.add_argument("--exemplars", type=int, default=d.learner.exemplars,
                        help="instances a concept keeps as exemplars (0 = none, the paper's)")
    parser.add_argument("--exemplar-margin", type=int, default=d.learner.exemplar_margin,
                        help="samples of context kept each side of an exemplar")
    parser.add_argument("--quantile", type=float, default=d.learner.scale_quantile,
                        help="CMD's d_x: this quantile of the pair distances (1 = the "
                             "paper's maximum)")
    parser.add_argument("--zeta", type=float, default=d.learner.zeta,
                        help="CMD's extension tolerance (paper: 0.2)")
    parser.add_argument("--alpha", type=float, default=None,
                        help="CMD's seed length as a fraction of L_min (default: alpha = zeta, "
                             "the paper's)")
    parser.add_argument("--l-min", type=int, default=d.learner.l_min,
                        help="shortest concept in samples (paper: 120 = 6 s); the other lengths "
                             "follow it as in the paper")
    parser.add_argument("--working-memory", type=int, default=d.learner.working_memory_size,
                        metavar="N",
                        help="windows the learner's working memory W holds (paper: 10)")
    parser.add_argument("--memory-order", choices=("joint", "long_first"),
                        default=d.learner.memory_order,
                        help="when long- and short-term concepts both match a window: the "
                             "better of the two (joint), or long-term memory first "
                             "(long_first, Algorithm 1)")
    parser.add_argument("--explained", choices=EXPLAINED_RULES,
                        default=d.learner.explained,
                        help="which known concepts keep a new motif over their stretch from "
                             "becoming a concept: any (stretch, default), only those holding "
                             "every dimension of the motif (dimensions), or none (the paper's)")
    parser.add_argument("--split", action=argparse.BooleanOptionalAction,
                        default=d.learner.split,
                        help="a concept whose exemplars move on a sensor it lacks in some and "
                             "stay still there in others splits in two (smcl.split; the "
                             "default since session 25); --no-split: the paper's concepts "
                             "never split")
    parser.add_argument("--split-min", type=int, default=d.learner.split_min, metavar="N",
                        help="with --split: exemplars needed on each side of a split")
    parser.add_argument("--split-active", type=float, default=d.learner.split_active,
                        metavar="X",
                        help="with --split: a sensor moves in an instance when its range there "
                             "is at least X")
    parser.add_argument("--split-depth", type=int, default=d.learner.split_depth, metavar="N",
                        help="with --split: a concept that N splits made splits no more "
                             "(default: no limit)")
    parser.add_argument("--split-mu", choices=SPLIT_MU_RULES, default=d.learner.split_mu,
                        help="with --split: the new concept's mu from its instances' distances "
                             "to its center (center, default) or to each other (pairs, the "
                             "rule of sessions 18-24)")
    parser.add_argument("--horizon", type=int, default=d.behavior.horizon,
                        help="time constant (steps) of a concept behavior's prediction error; "
                             "0 = the paper's mean since the replay started (default 1 with "
                             "track; 40 measured best with start_match)")
    parser.add_argument("--grow", action=argparse.BooleanOptionalAction, default=d.learner.grow,
                        help="concepts grow past their ends where their instances agree "
                             "(smcl.growth); --no-grow: the paper's extent, fixed at discovery")
    parser.add_argument("--grow-min", type=int, default=d.learner.grow_min, metavar="N",
                        help="with --grow: instances a concept needs before it grows")
    parser.add_argument("--corner-steps", type=int, default=d.corner_steps,
                        help="scoring: steps at a corner that make a stretch a corner's "
                             "(0 = every step its own type, the reading before)")
    parser.add_argument("--label-vote", choices=LABEL_VOTES, default=d.label_vote,
                        help="scoring: a concept's occurrences vote for its label with their "
                             "in-range steps (default) or one vote each (occurrences)")
    parser.add_argument("--consolidate", type=int, default=d.consolidate, metavar="N",
                        help="when a learning session ends, short-term concepts with at least N "
                             "instances move to long-term memory (default 2: all; 0: none, the "
                             "paper's)")
    parser.add_argument("--consolidate-length", type=int, default=d.consolidate_length,
                        metavar="L", help="with --consolidate: only short-term concepts at least "
                                          "L samples long move (default 0: any)")
    parser.add_argument("--consolidate-skip-parts", action=argparse.BooleanOptionalAction,
                        default=d.consolidate_skip_parts,
                        help="with --consolidate: a short-term concept found part of a "
                             "long-term one, on their exemplars (smcl.subsumption.find_parts, "
                             "--containment, --defer-length), stays in short-term memory")
    parser.add_argument("--merge-partials", action="store_true",
                        help="fold concepts that are part of a longer one into it before "
                             "evaluation (smcl.subsumption)")
    parser.add_argument("--part-ratio", type=float, default=d.part_ratio, metavar="R",
                        help="with --merge-partials: a concept is folded into a longer one only "
                             "if at most R times its length (default: any shorter)")
    parser.add_argument("--defer-parts", action=argparse.BooleanOptionalAction,
                        default=d.defer_parts,
                        help="a concept found part of longer ones, on their exemplars, defers "
                             "to them: each whole takes its evidence, so the part is never more "
                             "active than a whole of it (smcl.subsumption.find_parts)")
    parser.add_argument("--containment", type=float, default=d.containment, metavar="C",
                        help="with --defer-parts or --consolidate-skip-parts: a part fits in its "
                             "whole's exemplars at most C "
                             "times worse than among its own")
    parser.add_argument("--defer-length", type=float, default=d.defer_length, metavar="R",
                        help="with --defer-parts or --consolidate-skip-parts: a part is at most R "
                             "times its whole's length")
    parser.add_argument("--adapt", action="store_true",
                        help="evaluation sessions run the learner disabled: matches accommodate "
                             "the concepts (and add exemplars); no discovery or promotion")
    parser.add_argument("--json", metavar="PATH", help="write the full result as JSON")
    parser.add_argument("--save", metavar="DIR", dest="save_dir",
                        help="write one rerun recording per session to DIR")
    parser.add_argument("--save-concepts", metavar="DIR",
                        help="save each learning session's long-term memory to DIR")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _lookback(text: str) -> tuple[int, ...]:
    """Parse ``--lookback``: comma-separated integers, or ``none``."""
    if text.strip().lower() in ("none", ""):
        return ()
    try:
        return tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers or 'none', got {text!r}") from None


# the configuration fields whose flag has another name, so that an error names the flag
_FLAG_OF = {"scale_quantile": "--quantile", "working_memory_size": "--working-memory",
            "save_dir": "--save", "merge_partials": "--merge-partials"}


def config_from_args(args) -> ExperimentConfig:
    """Build the protocol from parsed ``smcl experiment`` flags.

    Raises
    ------
    ConfigError
        A flag's value is refused; the message starts with the flag.
    """
    try:
        return _config_from_args(args)
    except ConfigError as exc:
        text = str(exc)
        field_name = text.split(" ", 1)[0]
        flag = _FLAG_OF.get(field_name, "--" + field_name.replace("_", "-"))
        if field_name in _FLAG_OF or field_name in vars(args):
            raise ConfigError(flag + text[len(field_name):]) from None
        raise


def _config_from_args(args) -> ExperimentConfig:
    kwargs = {}
    if args.workers is not None:
        kwargs["workers"] = args.workers
    behavior = ConceptBehaviorConfig(trigger=args.trigger, horizon=args.horizon or None,
                                     track_length=args.track_length, model=args.model,
                                     prior=args.prior, lookback=args.lookback, tie=args.tie,
                                     tie_break=args.tie_break,
                                     share_margin=args.share_margin, velocity=args.velocity)
    return ExperimentConfig(sessions=args.sessions, learn_every=args.learn_every,
                            minutes=args.minutes, learn_minutes=args.learn_minutes,
                            first_learn_minutes=args.first_learn_minutes,
                            seed=args.seed, memory=args.memory,
                            merge_partials=args.merge_partials, part_ratio=args.part_ratio,
                            defer_parts=args.defer_parts, containment=args.containment,
                            defer_length=args.defer_length,
                            adapt=args.adapt,
                            corner_steps=args.corner_steps, label_vote=args.label_vote,
                            consolidate=args.consolidate,
                            consolidate_length=args.consolidate_length,
                            consolidate_skip_parts=args.consolidate_skip_parts,
                            behavior=behavior,
                            save_dir=args.save_dir,
                            learner=LearnerConfig(l_min=args.l_min, scale_quantile=args.quantile,
                                                  zeta=args.zeta, alpha=args.alpha,
                                                  exemplars=args.exemplars,
                                                  exemplar_margin=args.exemplar_margin,
                                                  grow=args.grow, grow_min=args.grow_min,
                                                  working_memory_size=args.working_memory,
                                                  memory_order=args.memory_order,
                                                  explained=args.explained,
                                                  split=args.split, split_min=args.split_min,
                                                  split_active=args.split_active,
                                                  split_depth=args.split_depth,
                                                  split_mu=args.split_mu),
                            **kwargs)


def main(args, stop=None) -> int:
    """Run ``smcl experiment`` with parsed flags; print the table. `stop`: as `run_experiment`."""
    cfg = config_from_args(args)
    if args.save_concepts:
        os.makedirs(args.save_concepts, exist_ok=True)
    result = run_experiment(cfg, progress=not args.quiet, save_concepts_dir=args.save_concepts,
                            stop=stop)
    print(format_table(result))
    if args.json:
        try:
            write_json(result, args.json)
        except OSError as exc:  # checked before the run; a disk can still fill up
            print(f"smcl experiment: error: --json {args.json}: could not write "
                  f"({exc.strerror or exc}); the table above is the result", file=sys.stderr)
            return 1
        print(f"wrote {args.json}")
    return 0
