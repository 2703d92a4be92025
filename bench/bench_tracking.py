"""Concept behaviors' tracking: evaluation sessions with today's code against the code before.

The protocol's time goes mostly to its 45 evaluation sessions, and theirs to the concept
behaviors: every control step each one validates the sensors (`smcl.errors.check_vector`),
pushes them into its exemplar bank (`_ExemplarBank.push`: one matrix-vector product and a few
passes over every stretch) and looks for the nearest stretch (`_ExemplarBank.nearest`). This
benchmark learns the protocol's first two learning sessions (seed 0), then runs one evaluation
session with its long-term memory as behaviors, twice with today's code and twice with those
three functions as they were before (`_old_tracking`, kept here as the baseline), interleaved,
and prints the best CPU seconds of each, the ratio, and whether all four runs gave the same
tally (scored steps, confusion) and contested-step counts.

``python -m bench tracking``; ``BENCH_TRACKING_MINUTES`` sets the evaluation session's length
(default 3 simulated minutes).
"""

from __future__ import annotations

import os
import time
from contextlib import contextmanager

import numpy as np

from app import experiment
from app.experiment import ExperimentConfig
from smcl.distance import one_blas_thread


def _old_check_vector(x, size: int, *, what: str = "sample"):
    """`smcl.errors.check_vector` before its fast path (every check on every call)."""
    from smcl.errors import _checked_vector

    return _checked_vector(x, size, what)


def _old_push(self, x: np.ndarray) -> None:
    """`_ExemplarBank.push` before: a new array per term, the ring's steps made every call."""
    x = self._sample(x)
    p = self._e2 - 2.0 * (self._e @ x) + float(x @ x)
    self._p.append(p)
    k, n = self.k, self._n
    self._heads[self._t % k] = p[:k]
    self._t += 1
    if len(self._p) < k:
        return
    if self._d is None or self._since_refresh >= self.REFRESH:
        self._d = self._exact()
        self._since_refresh = 0
    else:
        old = self._p[0]
        d = np.empty(n)
        d[1:] = self._d[:-1] + p[k:k + n - 1] - old[:n - 1]
        steps = np.arange(k)
        d[0] = self._heads[(self._t - k + steps) % k, steps].sum()
        self._d = d
        self._since_refresh += 1
    if self.lookback > 1:
        self._past.append(self._d)


def _old_nearest(self):
    """`_ExemplarBank.nearest` before: the invalid stretches masked by `np.where` every call."""
    if self._d is None:
        return None
    d = np.where(self._invalid, np.inf, self._d)
    row = int(np.argmin(d))
    return row, max(float(d[row]), 0.0) / self.k


@contextmanager
def _old_tracking():
    """Put the three functions back as they were for the duration."""
    import smcl.concept_behavior as cb

    saved = cb.check_vector, cb._ExemplarBank.push, cb._ExemplarBank.nearest
    cb.check_vector, cb._ExemplarBank.push, cb._ExemplarBank.nearest = (
        _old_check_vector, _old_push, _old_nearest)
    try:
        yield
    finally:
        cb.check_vector, cb._ExemplarBank.push, cb._ExemplarBank.nearest = saved


def _session(cfg, concepts, labels, categories):
    t0 = time.process_time()
    out = experiment._evaluate((cfg, 2, concepts, labels, categories, {}))
    tally = out["tally"]
    return time.process_time() - t0, (tally.as_dict(), out["partial_over_full"])


def main() -> None:
    minutes = float(os.environ.get("BENCH_TRACKING_MINUTES", "3"))
    cfg = ExperimentConfig(seed=0, minutes=minutes, learn_minutes=10)
    with one_blas_thread():
        *_, learned = experiment._learn_chain(cfg, cfg.learning_sessions[:2])
        concepts = learned.concepts
        labels = {f"concept-{s.id}": s.label for s in learned.scores}
        categories = {f"concept-{s.id}": s.category for s in learned.scores}
        print(f"{len(concepts)} concept behaviors (seed 0, after session 11), an evaluation "
              f"session of "
              f"{minutes:g} simulated minutes, best of 2 interleaved runs, one BLAS thread")
        new, old = [], []
        for _ in range(2):
            new.append(_session(cfg, concepts, labels, categories))
            with _old_tracking():
                old.append(_session(cfg, concepts, labels, categories))
    best_new, best_old = min(c for c, _ in new), min(c for c, _ in old)
    same = all(r == old[0][1] for _, r in new + old)
    print(f"  before: {best_old:6.2f} s CPU")
    print(f"  now:    {best_new:6.2f} s CPU   ({best_old / best_new:.2f}x)")
    tally = new[0][1][0]
    print(f"  the same tally and contested steps in all four runs: {'yes' if same else 'NO'} "
          f"({tally['samples']} scored steps, accuracy {tally['accuracy'] or 0:.4f})")


if __name__ == "__main__":
    main()
