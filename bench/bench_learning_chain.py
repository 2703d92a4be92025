"""The five lifelong learning sessions of the protocol, replayed through learners of other settings.

``python -m bench.bench_learning_chain [--seeds 0,1] [--config '{"field": value}'] [--refresh]
[--learn-minutes M] [--consolidate N]``

A learning session's stream does not depend on the learner: only Avoid and Wander drive, and the
learner only reads ``[obs, action]``. So each seed's learning sessions (1, 11, 21, 31, 41 of the
default protocol: the same world seeds and minutes) are run once in the world and cached in
``/tmp/smcl_chain_<seed>.npz`` (the vectors and, apart, the ground truth; with
``--learn-minutes M``, M simulated minutes a learning session, in
``/tmp/smcl_chain_<seed>_<M>min.npz``). Then one lifelong learner of the default settings and
one of ``LearnerConfig(**config)`` read them (each consolidating at the end of every session
as the protocol does; ``--consolidate N`` for the config's learner alone), and both are scored
after each session as ``app.experiment`` scores them. It prints, per seed and in total, the
basic concepts held after each session, the sessions holding all four, and the partial and
extra concepts each session learned: the config against the default in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from smcl import ConceptLearner, LearnerConfig

CACHE = "/tmp/smcl_chain_{seed}.npz"


def record(cfg, refresh: bool = False, cache: str | None = CACHE) -> dict:
    """The learning sessions' streams and truth of the protocol `cfg` (cached per seed)."""
    from app.behaviors import Avoid, Wander
    from app.experiment import session_seed
    from app.session import Session
    from bench.bench_world_learning import Tap

    path = cache.format(seed=cfg.seed) if cache else None
    if path and cfg.learning_minutes != cfg.minutes:
        path = path.removesuffix(".npz") + f"_{cfg.learning_minutes:g}min.npz"
    if path and os.path.exists(path) and not refresh:
        z = np.load(path)
        return {k: z[k] for k in z.files}
    sessions = cfg.learning_sessions
    rows: list = []
    ends: list[int] = []

    for session in sessions:
        with Session(cfg.world, seed=session_seed(cfg.seed, session),
                     behaviors=[Avoid(), Wander()], observers=[Tap(rows)]) as s:
            s.run(minutes=cfg.learning_minutes)
        ends.append(len(rows))
    out = {"X": np.array([r[0] for r in rows]), "kinds": np.array([r[1] for r in rows]),
           "things": np.array([r[2] for r in rows]), "sessions": np.array(sessions),
           "ends": np.array(ends)}
    if path:
        np.savez(path, **out)
    return out


@dataclass
class Chain:
    """What a lifelong learner holds after each learning session, scored."""

    basic: list[int]          # basic concepts held after each session
    missing: list[list[str]]  # the types with no basic concept after each session
    partial_new: int          # partial concepts, each counted in the session that learned it
    extra_new: int
    scores: list              # per session: the scored long-term memory
    seconds: float


def replay(data: dict, config: LearnerConfig, corner_steps: int, consolidate: int = 0,
           consolidate_length: int = 0) -> Chain:
    """Feed the recorded sessions to one lifelong learner; score it after each.

    With `consolidate`, each session ends as the protocol's does
    (``ConceptLearner.consolidate(consolidate, consolidate_length)``).
    """
    from app.scoring import TYPES
    from bench.bench_world_learning import score

    learner = ConceptLearner(config)
    learner.enabled = True
    basic, missing, per_session, seen = [], [], [], set()
    partial = extra = 0
    start, t0 = 0, time.perf_counter()
    for end in data["ends"]:
        learner.process(data["X"][start:end])
        if consolidate:
            learner.consolidate(consolidate, consolidate_length)
        start = int(end)
        scores = score(learner, data["kinds"][:start], data["things"][:start], corner_steps)
        basic.append(sum(s.category == "basic" for s in scores))
        held = {s.label for s in scores if s.category == "basic"}
        missing.append([t for t in TYPES if t not in held])
        partial += sum(s.category == "partial" and s.id not in seen for s in scores)
        extra += sum(s.category == "extra" and s.id not in seen for s in scores)
        seen |= {s.id for s in scores}
        per_session.append(scores)
    return Chain(basic, missing, partial, extra, per_session, time.perf_counter() - t0)


def _line(name: str, chains: list[Chain]) -> str:
    n = sum(len(c.basic) for c in chains)
    four = sum(b == 4 for c in chains for b in c.basic)
    missed = Counter(t for c in chains for m in c.missing for t in m).most_common()
    return (f"{name:>8}: all four basics in {four} of {n} sessions, "
            f"{sum(sum(c.basic) for c in chains) / n:.2f} basic, "
            f"{sum(c.partial_new for c in chains) / n:.2f} partial and "
            f"{sum(c.extra_new for c in chains) / n:.2f} extra a session; sessions without a "
            f"basic concept of a type: "
            + (", ".join(f"{t} {k}" for t, k in missed) or "none"))


def main() -> None:
    from app.experiment import ExperimentConfig

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1")
    parser.add_argument("--config", default="{}", help="LearnerConfig fields, as JSON")
    parser.add_argument("--refresh", action="store_true", help="record the worlds again")
    parser.add_argument("--learn-minutes", type=float, default=None, metavar="M",
                        help="simulated minutes of each learning session (default: the "
                             "protocol's)")
    parser.add_argument("--consolidate", type=int, default=None, metavar="N",
                        help="the config's learner consolidates at N instances (default: the "
                             "protocol's, like the default learner)")
    args, _ = parser.parse_known_args()
    changes = {k: tuple(v) if isinstance(v, list) else v
               for k, v in json.loads(args.config).items()}
    base, other = [], []
    for seed in (int(s) for s in args.seeds.split(",")):
        cfg = ExperimentConfig(seed=seed, workers=1, learn_minutes=args.learn_minutes)
        data = record(cfg, refresh=args.refresh)
        a = replay(data, cfg.learner, cfg.corner_steps, cfg.consolidate, cfg.consolidate_length)
        b = replay(data, replace(cfg.learner, **changes), cfg.corner_steps,
                   cfg.consolidate if args.consolidate is None else args.consolidate,
                   cfg.consolidate_length)
        base.append(a)
        other.append(b)
        print(f"seed {seed}: basic held {a.basic} -> {b.basic}, partial {a.partial_new} -> "
              f"{b.partial_new}, extra {a.extra_new} -> {b.extra_new}; "
              f"{a.seconds:.0f} s -> {b.seconds:.0f} s ({a.seconds / b.seconds:.2f}x)",
              flush=True)
    print(_line("default", base))
    print(_line("config", other), changes,
          "" if args.consolidate is None else f"consolidate {args.consolidate}")


if __name__ == "__main__":
    main()
