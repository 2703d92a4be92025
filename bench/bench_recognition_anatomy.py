"""Where recognition goes wrong: every mistake of the protocol's recognition, by its cause.

For each experiment seed, the learning sessions run exactly as ``smcl experiment`` runs them
(lifelong memory, `app.experiment._learn_chain`), and a few evaluation sessions of each block
(``SMCL_BENCH_EVAL_OFFSETS``, default the 2nd and 6th after each learning session) run with the
block's concepts as behaviors, as `app.experiment._evaluate` runs them. At every step with a
thing in range and a concept active above Wander, the recogniser is the one
`smcl.concept_behavior.recognise` picks (so the figures are the protocol's recognition on those
sessions), and a wrong step gets one cause (`cause`):

- ``type not learned``: no concept of the memory carries the nearest thing's type as its label;
- ``right type idle``: some concept does, but none of them is active;
- ``nearer over 1 s``: an active concept of the right type exists, but the recogniser's last
  second of sensors is nearer (by more than the tie tolerance) than any of theirs;
- ``lost over m s``, for each ``m`` of the behaviors' lookback (default 2): tied over the last
  second, and the lookback found the recogniser nearer over the last ``m`` track lengths (``m``
  seconds at the default track length);
- ``tied to the end``: tied through the lookback; the tie-break (share, then count) chose.

Beside it, the steps whose last second ties concepts of different labels (``mixed ties``): how
many, how many the rule gets right, and how many it could (some tied concept has the right
label), and the paper's rule (the most active one) on the same steps, as the baseline. All of it
uses the ground truth, for evaluation only; the learner never sees it.

``python -m bench recognition_anatomy``; ``SMCL_BENCH_SEEDS=0,1,2,3,4`` picks the experiment
seeds (default 0,1; about 1.5 minutes a seed on an otherwise idle 2-core machine);
``SMCL_BENCH_DEFER_PARTS=1`` links each block's parts to their wholes as ``smcl experiment
--defer-parts`` does (`smcl.subsumption.find_parts`, `ConceptBehavior.defer_to`).
"""

from __future__ import annotations

import os
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from app.behaviors import Avoid, Wander
from app.experiment import ExperimentConfig, RecognitionLog, _learn_chain, session_seed
from app.session import Session
from smcl.concept_behavior import ConceptBehavior, ConceptBehaviorConfig, distance_of

DEFAULT_LOOKBACK = ConceptBehaviorConfig().lookback


def causes(lookback=DEFAULT_LOOKBACK) -> tuple[str, ...]:
    """Return the causes a step can get with the behaviors' `lookback`, ``"right"`` first."""
    return ("right", "type not learned", "right type idle", "nearer over 1 s",
            *(f"lost over {m} s" for m in lookback), "tied to the end")


CAUSES = causes()  # with the default lookback


@dataclass(frozen=True)
class Active:
    """One active concept behavior at one step: its distances over 1 and the lookback's lengths."""

    name: str
    d: tuple  # (d over 1 track length, then over each m of the lookback, None where unknown)
    n: int


def cause(truth: str, winner: str, active: list[Active], labels: dict[str, str],
          tie: float, lookback=DEFAULT_LOOKBACK) -> str:
    """Return why the step was recognised wrong (or ``"right"``); see the module docstring.

    `active` in the behaviors' order, `labels` every concept behavior's label (active or not),
    `tie` the recognition's tie tolerance, `lookback` the behaviors' (``Active.d`` holds one
    distance for each of its lengths after the 1-s one).
    """
    if labels[winner] == truth:
        return "right"
    if truth not in labels.values():
        return "type not learned"
    right = [a for a in active if labels[a.name] == truth]
    if not right:
        return "right type idle"
    won = next(a for a in active if a.name == winner)
    best = min(right, key=lambda a: a.d[0])
    if best.d[0] > won.d[0] + tie:
        return "nearer over 1 s"
    for j, m in enumerate(lookback, start=1):
        if best.d[j] is not None and won.d[j] is not None and best.d[j] > won.d[j] + tie:
            return f"lost over {m} s"
    return "tied to the end"


class StepLog(RecognitionLog):
    """`RecognitionLog` that also keeps, at each step it scores, the recogniser and the actives."""

    def __init__(self, labels: dict[str, str], floor: float, behaviors) -> None:
        super().__init__(labels, {}, floor, behaviors)
        self.rows: list[tuple[str, str, list[Active]]] = []

    def on_step(self, session, record, events) -> None:  # noqa: D102
        super().on_step(session, record, events)
        if self.last is None:
            return
        truth, winner = self.last
        active = []
        for b in self.behaviors:
            if b.activation > self.floor:
                d1 = distance_of(b.activation)
                longer = tuple(b.distance_over(m) for m in b.config.lookback)
                active.append(Active(b.name, (d1, *longer), int(getattr(b.concept, "n", 1))))
        self.rows.append((truth, winner.name, active))


def _evaluate(args):
    cfg, session, concepts, labels, parts = args
    behaviors = [ConceptBehavior(c, cfg.learner.n_sensors, cfg.learner.n_motors, cfg.behavior)
                 for c in concepts]
    by_id = {c.id: b for c, b in zip(concepts, behaviors, strict=True)}
    for part, wholes in parts.items():  # as app.experiment._evaluate links them
        by_id[part].defer_to(*(by_id[w] for w in wholes))
    wander = Wander()
    log = StepLog(labels, wander.activation, behaviors)
    with Session(cfg.world, seed=session_seed(cfg.seed, session),
                 behaviors=[Avoid(), wander, *behaviors], observers=[log]) as s:
        s.run(minutes=cfg.minutes)
    return session, log.rows


def anatomy(cfg: ExperimentConfig, offsets=(2, 6), workers: int = 2) -> dict:
    """Run the learning chain and the chosen evaluation sessions; count steps by cause.

    Returns ``{"causes": Counter, "confusion": Counter of (truth, label, cause), "steps",
    "mixed", "mixed_right", "mixed_could", "paper_right", "labels": {block: labels}}``.
    """
    lookback = cfg.behavior.lookback
    blocks, jobs = {}, []
    for outcome in _learn_chain(cfg, cfg.learning_sessions):
        blocks[outcome.session] = {f"concept-{s.id}": s.label for s in outcome.scores}
        jobs += [(cfg, outcome.session + k, outcome.concepts, blocks[outcome.session],
                  outcome.parts)
                 for k in offsets
                 if outcome.session + k <= min(outcome.session + cfg.learn_every - 1,
                                               cfg.sessions)]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(_evaluate, jobs))
    else:
        results = [_evaluate(job) for job in jobs]
    tie = cfg.behavior.tie
    out = {"causes": Counter(), "confusion": Counter(), "steps": 0, "mixed": 0,
           "mixed_right": 0, "mixed_could": 0, "paper_right": 0, "labels": blocks}
    for session, rows in results:
        labels = blocks[cfg.block_of(session)]
        for truth, winner, active in rows:
            why = cause(truth, winner, active, labels, tie, lookback)
            out["causes"][why] += 1
            out["confusion"][(truth, labels[winner], why)] += 1
            out["steps"] += 1
            least = min(a.d[0] for a in active)
            out["paper_right"] += labels[next(a for a in active if a.d[0] == least).name] == truth
            tied = {labels[a.name] for a in active if a.d[0] <= least + tie}
            if len(tied) > 1:
                out["mixed"] += 1
                out["mixed_right"] += why == "right"
                out["mixed_could"] += truth in tied
    return out


def main() -> None:
    seeds = [int(s) for s in os.environ.get("SMCL_BENCH_SEEDS", "0,1").split(",")]
    defer = os.environ.get("SMCL_BENCH_DEFER_PARTS", "0") not in ("", "0")
    offsets = tuple(int(s) for s in os.environ.get("SMCL_BENCH_EVAL_OFFSETS", "2,6").split(","))
    t0 = time.perf_counter()
    total = {"causes": Counter(), "confusion": Counter(), "steps": 0, "mixed": 0,
             "mixed_right": 0, "mixed_could": 0, "paper_right": 0}
    print(f"experiment seeds {seeds}, evaluation sessions block + {offsets}, default protocol"
          + (" with --defer-parts" if defer else ""))
    for seed in seeds:
        got = anatomy(ExperimentConfig(seed=seed, defer_parts=defer), offsets)
        n = got["steps"]
        print(f"  seed {seed}: {n} steps, recognition {100 * got['causes']['right'] / n:.1f} % "
              f"(the paper's rule {100 * got['paper_right'] / n:.1f} %), "
              f"mixed ties {100 * got['mixed'] / n:.1f} % of the steps", flush=True)
        for key in total:
            total[key] += got[key]
    n = total["steps"]
    print(f"  all: {n} steps; recognition {100 * total['causes']['right'] / n:.2f} % against "
          f"the paper's rule {100 * total['paper_right'] / n:.2f} % "
          f"({total['causes']['right'] / max(total['paper_right'], 1):.3f}x)")
    print("  the wrong steps by cause (share of all steps):")
    for why in CAUSES[1:]:
        print(f"    {why:<18} {100 * total['causes'][why] / n:6.2f} %")
    print("  the largest (truth -> label, cause):")
    wrong = [(k, v) for k, v in total["confusion"].items() if k[2] != "right"]
    for (truth, label, why), v in sorted(wrong, key=lambda kv: -kv[1])[:8]:
        print(f"    {truth + ' -> ' + label:<20} {why:<18} {100 * v / n:6.2f} %")
    m = max(total["mixed"], 1)
    print(f"  mixed ties (concepts of different labels within the tie over the last second): "
          f"{100 * total['mixed'] / n:.1f} % of the steps; right "
          f"{100 * total['mixed_right'] / m:.1f} %, some tied concept right "
          f"{100 * total['mixed_could'] / m:.1f} %")
    print(f"  ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
