"""Where the learner sends a corner's turn: the fate of each turn's change point, replayed.

``python -m bench.bench_corners [--seeds 0,1] [--config '{"field": value}']``

A corner passage (``app.scoring``) is wall following, a turn of about 27 steps in place, and wall
following along the next wall. The turn is the one thing that tells a corner from a wall, so a
corner concept can only be learned if the change point at the turn reaches motif discovery.
This replays each seed's five recorded learning sessions (``bench.bench_learning_chain``'s cache)
through one lifelong learner of the default settings and one of ``LearnerConfig(**config)``,
and sorts every turn by what the learner did with the change point nearest to it:

- ``no change point``: none within ``MARGIN`` steps of the turn;
- ``beside``: matched by a concept whose matched stretch ends before the turn or starts after
  it (the turn itself is left out), ``through``: by one whose stretch holds the turn's first
  step; of the matched, also counted: *blind* ones, by a concept that holds none of the change's
  sensor dimensions (the turn happened where it does not look), and *repeats*, stretches the
  concept already held;
- ``discovered``: motif discovery made a concept of it; ``working memory``: it found none and
  the window joined the working memory (or there was no window to cut).

The ground truth only finds the turns; the learners never see it.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from dataclasses import replace

import numpy as np

from smcl import ConceptLearner, LearnerConfig
from smcl.events import ChangePointEvent, Discovery, FailedDiscovery, Match

MARGIN = 30  # steps either side of a turn within which its change point is looked for
FATES = ("no change point", "beside", "through", "discovered", "working memory")


def turns(kinds, things, corner_steps: int) -> list[tuple[int, int]]:
    """The turns of every corner passage: the first and last corner step of each."""
    from app.scoring import NONE, interactions

    kinds = np.array([str(k) for k in kinds])
    out = []
    for i in interactions(list(kinds), things, kinds != NONE, corner_steps=corner_steps):
        if i.kind == "corner":
            steps = np.flatnonzero(kinds[i.start:i.stop] == "corner") + i.start
            out.append((int(steps.min()), int(steps.max())))
    return out


def fates(events, turn_spans, n_sensors: int) -> tuple[Counter, Counter]:
    """Sort the turns by what the learner did with their change points.

    Parameters
    ----------
    events : sequence of Event
        Everything the learner reported over the stream.
    turn_spans : sequence of (int, int)
        Each turn's first and last step.
    n_sensors : int
        Dimensions below it are sensors.

    Returns
    -------
    Counter over `FATES`, and a Counter of the matched turns that were ``blind`` and
    ``repeat``.
    """
    dims: dict[int, tuple[int, ...]] = {}
    cps: list[ChangePointEvent] = []
    decided: dict[int, object] = {}
    for e in events:
        if isinstance(e, Discovery):
            dims[e.concept_id] = tuple(e.dims)
        if isinstance(e, ChangePointEvent):
            cps.append(e)
        elif isinstance(e, (Match, Discovery, FailedDiscovery)):
            decided.setdefault(e.t, e)  # a window gives one decision (a Discovery per motif)
    times = np.array([c.t for c in cps], dtype=int)
    out, marks = Counter({f: 0 for f in FATES}), Counter(blind=0, repeat=0)
    for first, last in turn_spans:
        near = np.flatnonzero((times >= first - MARGIN) & (times <= last + MARGIN))
        if near.size == 0:
            out["no change point"] += 1
            continue
        cp = cps[int(near[np.argmin(np.abs(times[near] - first))])]
        what = decided.get(cp.t)
        if isinstance(what, Match):
            out["through" if what.start <= first < what.stop else "beside"] += 1
            held = set(dims.get(what.concept_id, ()))
            marks["blind"] += not held & {k for k in cp.dims if k < n_sensors}
            marks["repeat"] += bool(what.repeat)
        elif isinstance(what, Discovery):
            out["discovered"] += 1
        else:
            out["working memory"] += 1
    return out, marks


def run(data: dict, config: LearnerConfig, corner_steps: int) -> tuple[Counter, Counter]:
    """One lifelong learner over a seed's recorded learning sessions; its turns' fates."""
    learner = ConceptLearner(config)
    learner.enabled = True
    events = learner.process(data["X"])
    return fates(events, turns(data["kinds"], data["things"], corner_steps), config.n_sensors)


def _line(name: str, counts: Counter, marks: Counter) -> str:
    n = sum(counts.values())
    matched = counts["beside"] + counts["through"]
    return (f"{name:>8}: {n} turns; " + ", ".join(
        f"{f} {counts[f]} ({100 * counts[f] / max(n, 1):.0f} %)" for f in FATES)
        + f"; of the {matched} matched, blind {marks['blind']} and repeats {marks['repeat']}")


def main() -> None:
    from app.experiment import ExperimentConfig
    from bench.bench_learning_chain import record

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1")
    parser.add_argument("--config", default="{}", help="LearnerConfig fields, as JSON")
    args, _ = parser.parse_known_args()
    changes = {k: tuple(v) if isinstance(v, list) else v
               for k, v in json.loads(args.config).items()}
    totals = {"default": (Counter(), Counter()), "config": (Counter(), Counter())}
    for seed in (int(s) for s in args.seeds.split(",")):
        cfg = ExperimentConfig(seed=seed, workers=1)
        data = record(cfg)
        for name, lc in (("default", cfg.learner), ("config", replace(cfg.learner, **changes))):
            counts, marks = run(data, lc, cfg.corner_steps)
            totals[name][0].update(counts)
            totals[name][1].update(marks)
            print(f"seed {seed} " + _line(name, counts, marks), flush=True)
    for name, (counts, marks) in totals.items():
        print(_line(name, counts, marks), changes if name == "config" else "")


if __name__ == "__main__":
    main()
