"""What one 10-minute learning session on the robot's own stream yields, scored against the truth.

``python -m bench.bench_world_learning [--seeds 0,1,2] [--config '{"field": value}'] [--refresh]``

For each experiment seed the learning session's stream (``app.experiment._learn``'s session: the
same world seed, Avoid + Wander, 10 minutes) is recorded once to ``/tmp/smcl_world_<seed>.npz``
(sensorimotor vectors and, apart, the ground truth), then fed to a ``ConceptLearner`` built from
``LearnerConfig(**config)``. The learner sees the vectors only; the truth is used to score its
long-term concepts exactly as ``app.experiment.score_long_term`` does (label, purity, coverage,
category). Iterating on the learner does not need the world again.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter

import numpy as np

from smcl import ConceptLearner, LearnerConfig

CACHE = "/tmp/smcl_world_{seed}.npz"


class Tap:
    """Observer that appends each step's ``(sm, nearest_type, nearest_id)`` to `rows`."""

    def __init__(self, rows: list) -> None:
        self.rows = rows

    def on_reset(self, session) -> None:  # noqa: D102
        pass

    def on_close(self, session) -> None:  # noqa: D102
        pass

    def on_step(self, session, rec, events) -> None:  # noqa: D102
        self.rows.append((rec.sm, rec.info["nearest_type"], int(rec.info["nearest_id"])))


def record(seed: int, minutes: float = 10.0, refresh: bool = False) -> dict:
    """The learning session's stream and truth for `seed` (cached)."""
    path = CACHE.format(seed=seed)
    if os.path.exists(path) and not refresh:
        z = np.load(path)
        return {k: z[k] for k in z.files}
    from app.behaviors import Avoid, Wander
    from app.experiment import ExperimentConfig, session_seed
    from app.session import Session

    cfg = ExperimentConfig(minutes=minutes, workers=1, seed=seed)
    rows: list = []

    with Session(cfg.world, seed=session_seed(seed, 1), behaviors=[Avoid(), Wander()],
                 observers=[Tap(rows)]) as s:
        s.run(minutes=minutes)
    out = {"X": np.array([r[0] for r in rows]), "kinds": np.array([r[1] for r in rows]),
           "things": np.array([r[2] for r in rows])}
    np.savez(path, **out)
    return out


def score(learner: ConceptLearner, kinds, things, corner_steps: int | None = None) -> list:
    """Score the learner's long-term concepts as the experiment does (``score_concepts``)."""
    from types import SimpleNamespace

    from app.experiment import CORNER_STEPS, score_concepts

    kinds = [str(k) for k in kinds]
    truth = SimpleNamespace(kinds=kinds, things=things,
                            in_range=np.array([k != "none" for k in kinds]))
    return score_concepts(learner.long_term, truth,
                          CORNER_STEPS if corner_steps is None else corner_steps)


def run(seed: int, config: dict) -> dict:
    """One session: learner stats and its scored long-term concepts."""
    data = record(seed)
    learner = ConceptLearner(LearnerConfig(**config))
    t0 = time.perf_counter()
    learner.process(data["X"])
    elapsed = time.perf_counter() - t0
    scores = score(learner, data["kinds"], data["things"])
    cats = Counter(s.category for s in scores)
    basic = sorted({s.label for s in scores if s.category == "basic"})
    return {"seed": seed, "seconds": elapsed, "stats": dict(learner.stats), "scores": scores,
            "basic": basic, "categories": dict(cats), "learner": learner}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--config", default="{}")
    parser.add_argument("--refresh", action="store_true")
    args = parser.parse_args()
    config = json.loads(args.config)
    config = {k: tuple(v) if isinstance(v, list) else v for k, v in config.items()}
    for seed in (int(s) for s in args.seeds.split(",")):
        if args.refresh:
            record(seed, refresh=True)
        r = run(seed, config)
        st = r["stats"]
        print(f"seed {seed}: {r['seconds']:.0f} s, change points {st['change_points']}, "
              f"CMD {st['cmd_calls']}, discoveries {st['discoveries']}, promotions "
              f"{st['promotions']}, matches LM/SM {st['matches_long']}/{st['matches_short']}; "
              f"SM {len(r['learner'].short_term)}, LM {len(r['learner'].long_term)}; "
              f"basic {r['basic']} {r['categories']}")
        for s in r["scores"]:
            c = next(c for c in r["learner"].long_term if c.id == s.id)
            print(f"   LM {s.id:3d} {s.label:8s} {s.category:9s} purity {s.purity:.2f} "
                  f"coverage {s.coverage:.2f} n {s.n:3d} length {s.length:4d} dims {c.dims}")


if __name__ == "__main__":
    main()
