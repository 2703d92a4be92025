"""How much the last second of sensing says about the thing at hand, and how much concepts keep.

A diagnostic for recognition, not the learner. It records Avoid + Wander sessions (their streams
and ground truth), then scores nearest-neighbour votes: each in-range, non-silent step of a test
stream takes the label of the nearest 1-s stretch (the last ``K`` samples, squared distance
summed over the sensors) in a reference set. The most active concept behavior is exactly the one
with the nearest stretch (activation falls with distance), so these votes are what tracking
concept behaviors recognise with ``--prior 0 --lookback none``, without the arbiter (the
default compares near-ties again over the last 2 s and 4 s, then weighs a prior by count).

Part 1, the ceiling: references cut from one session *by ground truth* (every window, also
with each sample's change weighted as ``--velocity`` weighs it; all its
encounters; two encounters per type). Part 2, what learned concepts keep: the long-term memories
of learning sessions (run as ``smcl experiment`` runs them), each concept's stretches taken from
its center on its own dimensions (the paper's concept) or from its instances in the recorded
learning stream on all sensors, with a margin of context each side (``LearnerConfig.exemplars``,
``exemplar_margin``); labels are the experiment's majority labels.

``python -m bench recognition_ceiling``; ``SMCL_BENCH_SEEDS=0,1,2`` picks the experiment seeds
of part 2, ``SMCL_BENCH_EVAL=0,1,2`` the world seeds of the test streams.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from dataclasses import replace

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from app.experiment import ExperimentConfig, _learn
from bench.bench_recognition import _Stream, print_row
from bench.bench_recognition_learned import evaluation_stream
from smcl.concept_behavior import _with_velocity

K = 20  # 1 s at 20 Hz, the default track_length
N_SENSORS = 8
SILENCE = 0.02
MARGINS = (0, 25, 50, 100)
VELOCITIES = (1.0, 3.0, 5.0)  # weights of each sample's change, part 1


def stretches(a: np.ndarray) -> np.ndarray:
    """Every K-long stretch of `a` (T, D), flattened: (T - K + 1, K * D)."""
    return sliding_window_view(a, (K, a.shape[1]))[:, 0].reshape(-1, K * a.shape[1])


def test_steps(X, kinds, velocity: float = 0.0):
    """Stretches of a test stream's sensors ending at in-range, non-silent steps, with truth.

    With `velocity` > 0 each sample also holds its change since the one before, weighted
    (`smcl.concept_behavior.ConceptBehaviorConfig.velocity`).
    """
    truth = kinds[K - 1:]
    keep = (truth != "none") & np.any(X[K - 1:, :N_SENSORS] > SILENCE, axis=1)
    return stretches(_with_velocity(X[:, :N_SENSORS], velocity))[keep], truth[keep]


def nearest(W, refs) -> np.ndarray:
    """For each row of W, the smallest squared distance to any row of refs."""
    w2, r2 = np.einsum("ij,ij->i", W, W), np.einsum("ij,ij->i", refs, refs)
    return (w2[:, None] + r2[None] - 2 * W @ refs.T).min(axis=1)


def vote(tests, groups) -> float:
    """Mean accuracy over test streams of the nearest-stretch vote among labelled groups."""
    accs = []
    for W, truth in tests:
        d = np.stack([nearest(W, refs) for refs, _ in groups])
        labels = np.array([label for _, label in groups])
        accs.append(float(np.mean(labels[d.argmin(axis=0)] == truth)))
    return float(np.mean(accs))


def encounters(kinds, min_len=60, length=290, pre=10):
    """Ground-truth encounters: (start, stop, majority type) of runs in range, cut as concepts."""
    out, t, n = [], 0, len(kinds)
    while t < n:
        if kinds[t] != "none":
            s = t
            while t < n and kinds[t] != "none":
                t += 1
            if t - s >= min_len and s >= pre and s - pre + length <= n:
                cut = kinds[s - pre:s - pre + length]
                kind = Counter(cut[cut != "none"]).most_common(1)[0][0]
                out.append((s - pre, s - pre + length, str(kind)))
        t += 1
    return out


def learning_session(seed: int):
    """Learning session 1 of experiment seed `seed`: its long-term concepts, labels and stream."""
    keep = _Stream()
    learner, _, _, scores = _learn(replace(ExperimentConfig(), seed=seed), 1, observers=[keep])
    return learner.long_term, {s.id: s.label for s in scores}, np.array(keep.sm)


def instance_groups(concepts, labels, X, margin: int):
    """Each concept's stretches from its instances in the learning stream, all sensors."""
    groups = []
    for c in concepts:
        segs = [X[max(0, a - margin):min(len(X), b + margin), :N_SENSORS]
                for a, b in c.occurrences]
        groups.append((np.concatenate([stretches(s) for s in segs if len(s) >= K]),
                       labels[c.id]))
    return groups


def vote_center(tests, concepts, labels) -> float:
    """The vote with each concept's center on its own sensor dimensions (the paper's concept)."""
    accs = []
    for W, truth in tests:
        Wk = W.reshape(len(W), K, N_SENSORS)
        d = []
        for c in concepts:
            sensors = [i for i, dim in enumerate(c.dims) if dim < N_SENSORS]
            dims = [c.dims[i] for i in sensors]
            refs = stretches(c.center[:, sensors])
            d.append(nearest(Wk[:, :, dims].reshape(len(W), -1), refs))
        labs = np.array([labels[c.id] for c in concepts])
        accs.append(float(np.mean(labs[np.argmin(d, axis=0)] == truth)))
    return float(np.mean(accs))


def main() -> None:
    seeds = [int(s) for s in os.environ.get("SMCL_BENCH_SEEDS", "0,1,2").split(",")]
    evals = [int(s) for s in os.environ.get("SMCL_BENCH_EVAL", "0,1,2").split(",")]
    t0 = time.perf_counter()
    streams = [evaluation_stream(s) for s in evals]
    tests = [test_steps(*stream) for stream in streams]
    print(f"test streams: world seeds {evals}, 10 simulated minutes of Avoid + Wander each, "
          f"{sum(len(t) for _, t in tests)} in-range non-silent steps; last {K} samples, "
          f"{N_SENSORS} sensors")

    print("part 1: references cut by ground truth from world seed 5")
    X5, k5 = evaluation_stream(5)
    W5, t5 = test_steps(X5, k5)
    every = [(W5[t5 == kind], kind) for kind in sorted(set(t5))]
    rows = {"every window of the session": vote(tests, every)}
    found = encounters(k5)
    for per in (2, 1000):
        chosen, count = [], Counter()
        for a, b, kind in found:
            if count[kind] < per:
                count[kind] += 1
                chosen.append((stretches(X5[a:b, :N_SENSORS]), kind))
        rows[f"{sum(count.values())} encounters ({'2 per type' if per == 2 else 'all'})"] = \
            vote(tests, chosen)
    for w in VELOCITIES:
        Wv, tv = test_steps(X5, k5, w)
        rows[f"every window, change weighted {w:g}"] = vote(
            [test_steps(*stream, w) for stream in streams],
            [(Wv[tv == kind], kind) for kind in sorted(set(tv))])
    base = rows["every window of the session"]
    for name, acc in rows.items():
        print(f"  {name:<40} {100 * acc:5.1f}%   vs every window {acc / base:5.2f}x")

    print(f"part 2: long-term memories of learning session 1 of experiment seeds {seeds}")
    results: dict[str, list[float]] = {}
    for seed in seeds:
        concepts, labels, X = learning_session(seed)
        kinds = sorted(set(labels.values()))
        print(f"  seed {seed}: {len(concepts)} concepts ({', '.join(kinds) or 'none'})")
        if not concepts:
            continue
        results.setdefault("center, own dimensions (paper)", []).append(
            vote_center(tests, concepts, labels))
        for m in MARGINS:
            results.setdefault(f"instances, all sensors, margin {m}", []).append(
                vote(tests, instance_groups(concepts, labels, X, m)))
    base = None
    for name, accs in results.items():
        base = print_row(name, accs, base, "center", width=36)
    print(f"  ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
