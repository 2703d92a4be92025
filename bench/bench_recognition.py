"""Recognition mechanics alone: concept behaviors built from encounters cut by ground truth.

A diagnostic, not the learner: it takes a 10-minute session's stream, cuts two encounters of each
type of thing (by the ground truth, which the learner never sees) into "concepts" over all ten
dimensions, and runs evaluation sessions with them as behaviors. Recognition accuracy then
measures only how well the concept-behavior machinery (trigger, activation, its settings)
recognises, with concepts as good as single instances can be. Each stand-in is one instance, so
it has no exemplars and is tracked on its center (``model="center"``); exemplars are measured on
learned concepts by ``python -m bench recognition_learned``. Each setting is run on the same
evaluation seeds in the same run.

``python -m bench recognition``; ``SMCL_BENCH_SEEDS=11,12,13`` picks the evaluation seeds.
"""

from __future__ import annotations

import os
import time
from types import SimpleNamespace

import numpy as np

from app.behaviors import Avoid, Wander
from app.experiment import RecognitionLog
from app.session import Observer, Session
from smcl.concept_behavior import ConceptBehavior, ConceptBehaviorConfig

SETTINGS = {
    "paper (start_match, horizon=None)": ConceptBehaviorConfig(trigger="start_match",
                                                                 horizon=None),
    "start_match, horizon=40": ConceptBehaviorConfig(trigger="start_match", horizon=40),
    "start_match, h=40, sensorimotor": ConceptBehaviorConfig(trigger="start_match", horizon=40,
                                                             compare="sensorimotor"),
    "track 20": ConceptBehaviorConfig(model="center"),
    "track 40": ConceptBehaviorConfig(model="center", track_length=40),
    "track 20, horizon=40": ConceptBehaviorConfig(model="center", horizon=40),
}


class _Stream(Observer):
    """Keeps a session's stream, the nearest thing's type and the winning behavior."""

    def __init__(self):
        self.sm, self.kinds, self.winner = [], [], []

    def on_step(self, s, record, events):
        self.sm.append(record.sm)
        self.kinds.append(record.info["nearest_type"])
        self.winner.append(record.winner)


def oracle_concepts(seed: int = 5, minutes: float = 10, per_type: int = 2, pre: int = 10,
                    length: int = 290):
    """Cut `per_type` Avoid encounters of each type from one session into concept stand-ins."""
    log = _Stream()
    with Session(seed=seed, observers=[log]) as s:
        s.run(minutes=minutes)
    X, kinds = np.array(log.sm), np.array(log.kinds)
    avoid = np.array(log.winner) == "avoid"
    starts = np.flatnonzero(avoid & ~np.r_[False, avoid[:-1]])
    by_type: dict[str, list[int]] = {}
    for s0 in starts:
        seg = kinds[s0:s0 + length]
        if s0 < pre or s0 - pre + length > len(X) or not np.any(seg != "none"):
            continue
        vals, counts = np.unique(seg[seg != "none"], return_counts=True)
        kind = "corner" if "corner" in seg else str(vals[counts.argmax()])
        by_type.setdefault(kind, []).append(int(s0))
    concepts, labels = [], {}
    for kind, found in sorted(by_type.items()):
        for s0 in found[:per_type]:
            cid = len(concepts)
            concepts.append(SimpleNamespace(id=cid, center=X[s0 - pre:s0 - pre + length],
                                            dims=tuple(range(X.shape[1]))))
            labels[f"concept-{cid}"] = kind
    return concepts, labels


def evaluate(concepts, labels, config: ConceptBehaviorConfig, seed: int, minutes: float = 10):
    """Run one evaluation session; return (accuracy, samples)."""
    concept_behaviors = [ConceptBehavior(c, 8, 2, config) for c in concepts]
    log = RecognitionLog(labels, {}, floor=0.1, behaviors=concept_behaviors)
    with Session(seed=seed, behaviors=[Avoid(), Wander(), *concept_behaviors],
                 observers=[log]) as s:
        s.run(minutes=minutes)
    return log.tally.accuracy, log.tally.samples


def print_row(name: str, accs, base: float | None, against: str, width: int = 30) -> float:
    """Print one setting's accuracies, their mean and its ratio to `base`; return the base.

    The first row printed (``base`` None) is the baseline the others are compared with.
    """
    mean = float(np.mean(accs))
    base = mean if base is None else base
    print(f"  {name:<{width}} {' '.join(f'{100 * a:5.1f}%' for a in accs)}"
          f"   mean {100 * mean:5.1f}%   vs {against} {mean / base:5.2f}x", flush=True)
    return base


def main() -> None:
    seeds = [int(s) for s in os.environ.get("SMCL_BENCH_SEEDS", "11,12,13").split(",")]
    t0 = time.perf_counter()
    concepts, labels = oracle_concepts()
    kinds = sorted(set(labels.values()))
    print(f"{len(concepts)} concepts cut by ground truth from session seed 5 ({', '.join(kinds)}); "
          f"evaluation seeds {seeds}, 10 simulated minutes each")
    base = None
    for name, config in SETTINGS.items():
        accs = []
        for seed in seeds:
            acc, n = evaluate(concepts, labels, config, seed)
            accs.append(acc or 0.0)
        base = print_row(name, accs, base, "paper reading")
    print(f"  ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
