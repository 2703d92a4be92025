"""Scoring learned concepts against ground truth, for evaluation only.

The learner never sees any of this. Concepts are unlabelled; here each is given the majority
ground-truth type of the nearest thing over its occurrences, then judged basic, partial, extra or
duplicate by how its occurrences line up with the robot's *interactions*.

Definitions (a program decides each):

interaction
    A maximal run of steps during which one and the same thing (an object, a wall, a corner) is
    the nearest thing and lies within sensing range. Runs of the same thing separated by fewer
    than ``merge_gap`` steps out of range are one interaction.
corner passage (``corner_steps`` > 0, the default)
    The ground truth calls a step "corner" only while the body is within 5 cm of two walls, about
    27 steps of a turn that Avoid makes between following one wall and following the next. So a
    run is typed "corner" when at least ``corner_steps`` (1 s) of it are at a corner, as the
    world's encounter statistics type an encounter, else by its majority type (its corner steps
    counted as wall); contiguous runs along two walls that hold that many corner steps between
    them are one interaction, the corner passage, as they are one Avoid encounter. With
    ``corner_steps=0`` (the reading before) a run takes the type of its first step and nothing
    merges.
label of a concept
    The majority type over all in-range steps of all its occurrences. ``purity`` is that type's
    share; a concept none of whose occurrences ever has a thing in range is labelled ``none``.
    With ``corner_steps`` > 0 an occurrence with at least that many corner steps votes "corner"
    with all its in-range steps (it lived through the turn), and the corner steps of any other
    occurrence vote "wall". With ``vote="occurrences"`` each occurrence gives one vote instead,
    for the majority type of its steps so counted: the majority type over the occurrences.
coverage of an occurrence
    The share of the interaction it overlaps most that it covers. An occurrence *spans* the
    interactions of which it covers at least ``span_cover`` each.
extra
    A concept whose occurrences, in the median, span two or more interactions (a concatenation).
basic / partial
    Otherwise, a concept whose median coverage reaches ``full_cover`` is full, else partial. The
    full concept with the most instances of each type is that type's *basic* concept; other full
    concepts of the same type are *duplicates*.
recognition accuracy
    Over the evaluation steps with a thing in sensing range and a concept active above Wander, the
    share of steps at which the recognising concept's label is the nearest thing's type (the
    most active concept with ``prior = 0`` and ``lookback = ()``;
    `smcl.concept_behavior.recognise`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from smcl.errors import ConfigError

TYPES = ("cylinder", "cube", "wall", "corner")
NONE = "none"
CORNER_STEPS = 20  # 1 s at 20 Hz: how long a stretch must be at a corner to be a corner's
LABEL_VOTES = ("steps", "occurrences")  # how a concept's occurrences vote for its label


@dataclass(frozen=True)
class Interaction:
    """One interaction with one thing: steps ``[start, stop)``."""

    start: int
    stop: int
    kind: str
    thing: int

    @property
    def length(self) -> int:
        """Number of steps."""
        return self.stop - self.start


def interactions(kinds: Sequence[str], things: Sequence[int], in_range: Sequence[bool], *,
                 merge_gap: int = 10, corner_steps: int = CORNER_STEPS) -> list[Interaction]:
    """Cut a session's ground truth into interactions.

    Parameters
    ----------
    kinds : sequence of str
        Type of the nearest thing at each step.
    things : sequence of int
        An identifier of the nearest thing at each step (any int; -1 for none).
    in_range : sequence of bool
        Whether the nearest thing is within sensing range at each step.
    merge_gap : int
        Runs of the same thing separated by fewer out-of-range steps than this are merged.
    corner_steps : int
        Corner passages (module docstring): a run with at least this many corner steps is a
        corner, and contiguous runs along two walls with that many between them merge. 0: a run
        takes its first step's type and runs of different things never merge.

    Returns
    -------
    list of Interaction
        In time order.
    """
    kinds = list(kinds)
    things = np.asarray(things)
    in_range = np.asarray(in_range, dtype=bool)
    if not (len(kinds) == things.size == in_range.size):
        raise ValueError(
            f"kinds, things and in_range must have one entry per step, got lengths "
            f"{len(kinds)}, {things.size}, {in_range.size}"
        )
    out: list[Interaction] = []
    t, n = 0, in_range.size
    while t < n:
        if not in_range[t]:
            t += 1
            continue
        start, thing = t, int(things[t])
        while t < n and in_range[t] and int(things[t]) == thing:
            t += 1
        if out and out[-1].thing == thing and start - out[-1].stop < merge_gap:
            prev = out.pop()
            start = prev.start
        out.append(Interaction(start, t, kinds[start], thing))
    if corner_steps > 0:
        out = _corner_passages(out, kinds, merge_gap, corner_steps)
    return out


def _corner_passages(runs: list[Interaction], kinds: Sequence[str], merge_gap: int,
                     corner_steps: int) -> list[Interaction]:
    """Merge wall runs that meet at a corner into passages, then type every run."""
    def corners(r: Interaction) -> int:
        return sum(k == "corner" for k in kinds[r.start:r.stop])

    def walls(r: Interaction) -> bool:
        return all(k in ("wall", "corner") for k in kinds[r.start:r.stop] if k != NONE)

    merged: list[Interaction] = []
    for r in runs:
        prev = merged[-1] if merged else None
        if (prev is not None and r.start - prev.stop < merge_gap and walls(prev) and walls(r)
                and corners(prev) + corners(r) >= corner_steps):
            merged[-1] = Interaction(prev.start, r.stop, "corner", prev.thing)
        else:
            merged.append(r)
    out = []
    for r in merged:
        votes = Counter(k for k in kinds[r.start:r.stop] if k != NONE)
        kind = "corner" if votes["corner"] >= corner_steps else _majority(votes, "wall")
        out.append(Interaction(r.start, r.stop, kind, r.thing))
    return out


def _majority(votes: Counter, corner_as: str) -> str:
    """Return the most frequent type, a corner's steps counted as `corner_as`."""
    merged = Counter()
    for k, v in votes.items():
        merged[corner_as if k == "corner" else k] += v
    return merged.most_common(1)[0][0]


@dataclass(frozen=True)
class ConceptScore:
    """How one concept lines up with the ground truth."""

    id: int
    label: str
    purity: float
    coverage: float
    spans: float
    n: int
    length: int
    category: str = field(default="partial")  # basic, partial, extra, duplicate, unlabelled


def _overlap(a0: int, a1: int, b0: int, b1: int) -> int:
    return max(0, min(a1, b1) - max(a0, b0))


def score_concept(cid: int, occurrences: Iterable[tuple[int, int]], kinds: Sequence[str],
                  in_range: Sequence[bool], inters: Sequence[Interaction], *, n: int = 0,
                  length: int = 0, span_cover: float = 0.5,
                  corner_steps: int = CORNER_STEPS, vote: str = "steps") -> ConceptScore:
    """Label one concept and measure its coverage of interactions (category set later).

    `corner_steps` as in `interactions` (pass the same): an occurrence with at least that many
    corner steps votes "corner" with all its in-range steps, any other's corner steps vote
    "wall"; 0 counts every step as its own type.

    `vote` (`LABEL_VOTES`): ``"steps"`` (default) weighs each occurrence by its in-range steps;
    ``"occurrences"`` gives each occurrence one vote, for the majority type of its steps (as
    counted above), so that the label is the majority type over the concept's occurrences and a
    long occurrence does not outvote several short ones. ``purity`` is the winning type's share
    of the votes either way.
    """
    if vote not in LABEL_VOTES:
        raise ConfigError(f"vote must be one of {LABEL_VOTES}, got {vote!r}")
    votes: Counter[str] = Counter()
    coverages, spans = [], []
    starts = np.array([i.start for i in inters], dtype=int)
    for start, stop in occurrences:
        start, stop = max(0, int(start)), min(len(kinds), int(stop))
        own = Counter(kinds[t] for t in range(start, stop) if in_range[t])
        if corner_steps > 0 and own["corner"] >= corner_steps:
            own = Counter(corner=sum(own.values()))
        elif corner_steps > 0 and own["corner"]:
            own["wall"] += own.pop("corner")
        if vote == "steps":
            votes.update(own)
        elif own:
            votes[own.most_common(1)[0][0]] += 1
        # only interactions that can overlap [start, stop)
        lo = max(0, int(np.searchsorted(starts, start, side="right")) - 1)
        best, spanned = 0.0, 0
        for inter in inters[lo:]:
            if inter.start >= stop:
                break
            cover = _overlap(start, stop, inter.start, inter.stop) / inter.length
            best = max(best, cover)
            spanned += cover >= span_cover
        coverages.append(best)
        spans.append(spanned)
    total = sum(votes.values())
    if total == 0:
        return ConceptScore(cid, NONE, 0.0, 0.0, 0.0, n, length, "unlabelled")
    label, count = votes.most_common(1)[0]
    return ConceptScore(cid, label, count / total, float(np.median(coverages)),
                        float(np.median(spans)), n, length)


def categorise(scores: Sequence[ConceptScore], *, full_cover: float = 0.6) -> list[ConceptScore]:
    """Set each concept's category: basic, partial, extra, duplicate or unlabelled."""
    out: dict[int, ConceptScore] = {}
    full_by_type: dict[str, list[ConceptScore]] = {}
    for s in scores:
        if s.category == "unlabelled":
            out[s.id] = s
        elif s.spans >= 2:
            out[s.id] = _with(s, "extra")
        elif s.coverage >= full_cover:
            full_by_type.setdefault(s.label, []).append(s)
        else:
            out[s.id] = _with(s, "partial")
    for group in full_by_type.values():
        group = sorted(group, key=lambda s: (-s.n, s.id))
        out[group[0].id] = _with(group[0], "basic")
        for s in group[1:]:
            out[s.id] = _with(s, "duplicate")
    return [out[s.id] for s in scores]


def _with(s: ConceptScore, category: str) -> ConceptScore:
    return ConceptScore(s.id, s.label, s.purity, s.coverage, s.spans, s.n, s.length, category)


@dataclass
class Recognition:
    """Running tally of recognition over evaluation steps."""

    confusion: dict[str, Counter] = field(default_factory=dict)
    samples: int = 0
    correct: int = 0

    def add(self, truth: str, predicted: str) -> None:
        """Count one evaluation step: the nearest thing's type and the winning concept's label."""
        self.confusion.setdefault(truth, Counter())[predicted] += 1
        self.samples += 1
        self.correct += truth == predicted

    def merge(self, other: Recognition) -> None:
        """Add another tally (from another session or process) into this one."""
        for truth, row in other.confusion.items():
            self.confusion.setdefault(truth, Counter()).update(row)
        self.samples += other.samples
        self.correct += other.correct

    @classmethod
    def from_dict(cls, d: dict) -> Recognition:
        """Return the tally that `as_dict` gave ``d`` (its ``confusion``; the rest follows)."""
        confusion = {t: Counter(row) for t, row in d["confusion"].items()}
        return cls(confusion, sum(sum(row.values()) for row in confusion.values()),
                   sum(row.get(t, 0) for t, row in confusion.items()))

    @property
    def accuracy(self) -> float | None:
        """Share of correct steps (None before any)."""
        return self.correct / self.samples if self.samples else None

    def as_dict(self) -> dict:
        """JSON-ready: accuracy, samples and the confusion matrix (truth -> predicted -> count)."""
        return {
            "accuracy": self.accuracy,
            "samples": self.samples,
            "confusion": {
                t: dict(sorted(row.items())) for t, row in sorted(self.confusion.items())
            },
        }
