"""Recognition with *learned* concepts, replayed on recorded evaluation streams (a quick study).

For each learner setting, the learning session of each experiment seed is run exactly as
``smcl experiment`` runs it (`app.experiment._learn`), its long-term concepts are labelled the
experiment's way (`app.experiment.score_long_term`), and every concept-behavior setting is scored
on the same recorded Avoid + Wander evaluation streams: each step's sensors go to every concept
behavior, the executed command to ``executed``, and recognition is tallied as `RecognitionLog`
tallies it (the concept `smcl.concept_behavior.recognise` picks among those above Wander's
0.1, the most active one with ``prior=0, lookback=()``, vs the nearest thing's type).

Offline, the concept behaviors never drive, so this is the experiment's recognition only where
they would not have won the arbiter; during encounters Avoid (activation 1) always wins, so the
difference is confined to the few steps outside encounters. It exists to compare settings on
identical input in seconds; the full protocol (`smcl experiment`) gives the figures that count.

``python -m bench recognition_learned``; ``SMCL_BENCH_SEEDS=0,1,2,3,4`` picks the experiment seeds
(learning sessions), ``SMCL_BENCH_EVAL=11,12`` the world seeds of the evaluation streams.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

import numpy as np

from app.behaviors import Avoid, Wander
from app.experiment import ExperimentConfig, _learn
from app.scoring import Recognition
from app.session import Session
from bench.bench_recognition import _Stream
from smcl.concept_behavior import ConceptBehavior, ConceptBehaviorConfig, recognise
from smcl.config import LearnerConfig

LEARNERS = {
    "scale_quantile=1.0 (paper's d_x)": LearnerConfig(scale_quantile=1.0),
    "scale_quantile=0.97 (default)": LearnerConfig(),
}
BEHAVIORS = {
    "start_match, horizon=40": ConceptBehaviorConfig(trigger="start_match", horizon=40),
    "track 20, center": ConceptBehaviorConfig(model="center"),
    "track 20, center, h=20": ConceptBehaviorConfig(model="center", horizon=20),
    "track 10, exemplars": ConceptBehaviorConfig(track_length=10),
    "track 20, exemplars, paper's rule": ConceptBehaviorConfig(prior=0.0, lookback=()),
    "track 20, exemplars, prior alone": ConceptBehaviorConfig(lookback=()),
    "track 20, exemplars (default)": ConceptBehaviorConfig(),
    "track 40, exemplars": ConceptBehaviorConfig(track_length=40),
}


def evaluation_stream(seed: int, minutes: float = 10) -> tuple[np.ndarray, np.ndarray]:
    """An Avoid + Wander session of world seed `seed`: its stream and ground-truth types."""
    log = _Stream()
    with Session(seed=seed, behaviors=[Avoid(), Wander()], observers=[log]) as s:
        s.run(minutes=minutes)
    return np.array(log.sm), np.array(log.kinds)


def tally_stream(concepts, labels, config, X, kinds, n_sensors=8) -> Recognition:
    """Tally recognition of concept behaviors fed the recorded stream `X`."""
    behaviors = [ConceptBehavior(c, n_sensors, X.shape[1] - n_sensors, config) for c in concepts]
    label_of = {b.name: labels[c.id] for b, c in zip(behaviors, concepts, strict=True)}
    floor = Wander().activation
    tally = Recognition()
    for t in range(len(X)):
        for b in behaviors:
            b.step(X[t, :n_sensors], 0.05 * t)
            b.executed(X[t, n_sensors:])
        if kinds[t] == "none":
            continue
        winner = recognise(behaviors, floor)
        if winner is not None:
            tally.add(str(kinds[t]), label_of[winner.name])
    return tally


def main() -> None:
    seeds = [int(s) for s in os.environ.get("SMCL_BENCH_SEEDS", "0,1,2,3,4").split(",")]
    evals = [int(s) for s in os.environ.get("SMCL_BENCH_EVAL", "11,12").split(",")]
    t0 = time.perf_counter()
    streams = [evaluation_stream(s) for s in evals]
    print(f"learning sessions of experiment seeds {seeds}; evaluation streams of world seeds "
          f"{evals} (10 simulated minutes each, Avoid + Wander)")
    base = None
    for lname, learner in LEARNERS.items():
        sets = []
        for seed in seeds:
            lrn, _, _, scores = _learn(replace(ExperimentConfig(), seed=seed, learner=learner), 1)
            labels = {s.id: s.label for s in scores}
            cats = [f"{s.label[:3]} {s.category[0]} {s.purity:.2f}" for s in scores]
            sets.append((lrn.long_term, labels))
            print(f"  {lname} seed {seed}: {', '.join(cats) or 'no concept'}")
        for bname, behavior in BEHAVIORS.items():
            accs = []
            for concepts, labels in sets:
                tally = Recognition()
                for X, kinds in streams:
                    tally.merge(tally_stream(concepts, labels, behavior, X, kinds))
                accs.append(tally.accuracy or 0.0)
            mean = float(np.mean(accs))
            base = mean if base is None else base
            print(f"    {lname:<34} {bname:<30} "
                  f"{' '.join(f'{100 * a:5.1f}%' for a in accs)}   mean {100 * mean:5.1f}%"
                  f"   vs first row {mean / base:5.2f}x", flush=True)
    print(f"  ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
