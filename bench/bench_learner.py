"""Benchmark of the concept learner (``python -m bench learner``).

Prints, in one run:

1. the all-pairs subsequence kernel's time per window pair per dimension at the paper's sizes
   (windows of 2 L_max = 2400 samples, w_hat = 24: a 2377 x 2377 distance matrix) beside
   stumpy's ``aamp`` AB-join, a numpy matrix-product formulation and a naive broadcast;
2. the time per change point spent matching and per CMD call, on a planted stream;
3. the whole learner's real-time factor at 20 Hz on a 1e5-sample, 10-dimensional planted stream;
4. the learner on a real 10-minute learning session's stream (the world of experiment seed 0,
   Avoid + Wander, as ``app.experiment._learn`` runs it, recorded without a learner): CPU and
   wall seconds, the real-time factor at 20 Hz against the 100x target, change points and CMD
   calls, the time split (detector / matching / CMD / rest), and, in the same run, the learner's
   old hot paths (`_old_paths`: the float32 CMD kernel of every row against every column, its
   band a lag mask, ``d_x`` one dimension at a time on every lattice pair, the scipy t-test
   wrapper, one FFT pair per stretch) as the baseline, with OpenBLAS's default threads (as it
   ran) and on one thread, and how the results differ. The old paths run inside today's CMD
   (`smcl.motif._pair_motifs`), which computes a dimension with no row that may seed only when
   the AND asks for its threshold: that saving is in both columns, so the ratio is the hot
   paths' alone.

Environment: ``BENCH_LEARNER_SAMPLES`` shortens the stream of part 3 (default 100000);
``BENCH_LEARNER_STREAM=FILE.npz`` runs part 4 on a recorded stream (key ``X``) instead;
``BENCH_LEARNER_ABLATION=1`` adds 5., every reading switch of ``LearnerConfig`` flipped (one at
a time; the paper's reading where the default is ours) on planted streams (l_min = 40, 10
occurrences per type, seeds 0-5): how many streams end with exactly one long-term concept per
sensorimotor type, each at least 90 % pure, and no concept from the perceptual or motor patterns
(several minutes).
"""

from __future__ import annotations

import os
import time
from contextlib import contextmanager

import numpy as np

from smcl.config import LearnerConfig
from smcl.datasets.motifs import planted_motifs
from smcl.distance import subsequence_extrema

RATE_HZ = 20.0
TARGET_RTF = 100.0  # issue #4: the whole learner at >= 100x real time on a session's stream


def _best_of(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _median_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _matrix_product(a, b, m):
    """The textbook formulation: the whole float64 matrix, then min/argmin/max."""
    from numpy.lib.stride_tricks import sliding_window_view

    sa = sliding_window_view(a, m)
    sb = sliding_window_view(b, m)
    d = ((sa * sa).sum(1)[:, None] + (sb * sb).sum(1)[None, :] - 2.0 * sa @ sb.T) / m
    k = int(np.argmin(d))
    return d.flat[k], divmod(k, d.shape[1]), d.max()


def _naive_broadcast(a, b, m, rows=None):
    from numpy.lib.stride_tricks import sliding_window_view

    sa = sliding_window_view(a, m)[:rows]
    sb = sliding_window_view(b, m)
    d = ((sa[:, None, :] - sb[None, :, :]) ** 2).mean(axis=2)
    return d.min(), d.max()


def kernel() -> dict:
    """Part 1: the all-pairs kernel against its baselines."""
    rng = np.random.default_rng(0)
    n, m = 2400, 24
    a = np.cumsum(rng.standard_normal(n))
    b = np.cumsum(rng.standard_normal(n))
    ours = _median_of(lambda: subsequence_extrema(a, b, m), 15)
    product = _median_of(lambda: _matrix_product(a, b, m), 5)
    rows = 200  # the naive broadcast on all 2377 rows takes seconds: time a slice, scale up
    naive = _best_of(lambda: _naive_broadcast(a, b, m, rows), 2) * (n - m + 1) / rows
    out = {"ours_ms": ours * 1e3, "product_ms": product * 1e3, "naive_ms": naive * 1e3}
    try:
        import stumpy

        stumpy.aamp(a[:300], m, b[:300], ignore_trivial=False)  # compile outside the timing
        out["stumpy_ms"] = _median_of(
            lambda: stumpy.aamp(a, m, b, ignore_trivial=False), 5) * 1e3
    except ImportError:
        out["stumpy_ms"] = float("nan")
    fast = subsequence_extrema(a, b, m)
    slow = _matrix_product(a, b, m)
    out["agree"] = bool(np.isclose(fast.d_min, slow[0], rtol=1e-6, atol=1e-9)
                        and np.isclose(fast.d_max, slow[2], rtol=1e-9))
    print(f"kernel, one window pair, one dimension (2 x {n} samples, w_hat = {m}, "
          f"{n - m + 1} x {n - m + 1} distances):")
    print(f"  smcl subsequence_extrema  {out['ours_ms']:8.1f} ms")
    print(f"  stumpy aamp AB-join       {out['stumpy_ms']:8.1f} ms   "
          f"({out['stumpy_ms'] / out['ours_ms']:.1f}x ours)")
    print(f"  numpy matrix product      {out['product_ms']:8.1f} ms   "
          f"({out['product_ms'] / out['ours_ms']:.1f}x ours)")
    print(f"  naive broadcast           {out['naive_ms']:8.1f} ms   "
          f"({out['naive_ms'] / out['ours_ms']:.0f}x ours; {rows} rows timed, scaled)")
    print(f"  same extrema as the matrix product: {out['agree']}")
    return out


def learner(n_samples: int | None = None) -> dict:
    """Parts 2 and 3: matching and CMD per call, and the real-time factor, on a planted stream."""
    import smcl.learner as learner_module

    n_samples = int(os.environ.get("BENCH_LEARNER_SAMPLES", 100_000)) if n_samples is None \
        else n_samples
    stream = planted_motifs(l_min=120, n_occurrences=5, n_samples=n_samples, seed=0)
    config = LearnerConfig(n_sensors=8, n_motors=2)
    clock = {"match": 0.0, "match_calls": 0, "cmd": 0.0, "cmd_calls": 0, "detect": 0.0}
    real_match = learner_module.match_pattern
    real_cmd = learner_module.constrained_motif_discovery

    def timed_match(*args, **kw):
        t0 = time.perf_counter()
        try:
            return real_match(*args, **kw)
        finally:
            clock["match"] += time.perf_counter() - t0
            clock["match_calls"] += 1

    def timed_cmd(*args, **kw):
        t0 = time.perf_counter()
        try:
            return real_cmd(*args, **kw)
        finally:
            clock["cmd"] += time.perf_counter() - t0
            clock["cmd_calls"] += 1

    learner_module.match_pattern = timed_match
    learner_module.constrained_motif_discovery = timed_cmd
    try:
        lrn = learner_module.ConceptLearner(config)
        real_update = lrn.detector.update

        def timed_update(x):
            t0 = time.perf_counter()
            try:
                return real_update(x)
            finally:
                clock["detect"] += time.perf_counter() - t0

        lrn.detector.update = timed_update
        t0 = time.perf_counter()
        lrn.process(stream.X)
        wall = time.perf_counter() - t0
    finally:
        learner_module.match_pattern = real_match
        learner_module.constrained_motif_discovery = real_cmd
    windows = max(1, lrn.stats["windows"])
    stream_s = n_samples / RATE_HZ
    out = {
        "samples": n_samples, "wall_s": wall, "rtf": stream_s / wall,
        "detect_s": clock["detect"], "match_s": clock["match"], "cmd_s": clock["cmd"],
        "windows": lrn.stats["windows"], "cmd_calls": clock["cmd_calls"],
        "match_ms_per_window": clock["match"] / windows * 1e3,
        "cmd_ms_per_call": clock["cmd"] / max(1, clock["cmd_calls"]) * 1e3,
        "long_term": len(lrn.long_term), "short_term": len(lrn.short_term),
    }
    print(f"learner on a planted stream: {n_samples} samples x {config.n_dims} dims "
          f"(paper defaults: l_min {config.l_min}, l_max {config.l_max}, w_hat {config.w_hat}), "
          f"{sum(1 for k in stream.kinds.values() if k == 'sensorimotor')} sensorimotor types")
    print(f"  change points acted on     {out['windows']}")
    print(f"  matching                   {out['match_ms_per_window']:8.1f} ms per change point "
          f"(LM then SM)")
    print(f"  CMD                        {out['cmd_ms_per_call']:8.1f} ms per call "
          f"({out['cmd_calls']} calls)")
    print(f"  time: detector {out['detect_s']:.1f} s, matching {out['match_s']:.1f} s, "
          f"CMD {out['cmd_s']:.1f} s, total {wall:.1f} s")
    print(f"  real-time factor at {RATE_HZ:.0f} Hz: {out['rtf']:.0f}x "
          f"({stream_s:.0f} s of stream in {wall:.1f} s)")
    print(f"  concepts: {out['long_term']} long-term, {out['short_term']} short-term")
    for concept in lrn.long_term:
        types, label = _types_and_label(stream, concept)
        pure = sum(t == frozenset({label}) for t in types) / max(1, len(types))
        print(f"    LM concept {concept.id}: dims {concept.dims}, {concept.length} samples, "
              f"n = {concept.n}, majority {label} ({stream.kinds.get(label)}), {pure:.0%} pure")
    return out


# ---------------------------------------------------------------------- 4. a session's stream
def session_stream(seed: int = 0, minutes: float = 10.0) -> np.ndarray:
    """The sensorimotor stream of experiment `seed`'s first learning session, without a learner.

    The world, seed and behaviors of ``app.experiment._learn`` for session 1 (Avoid + Wander);
    the learner does not steer the robot, so the stream is the one it would have seen.
    """
    from app.behaviors import Avoid, Wander
    from app.experiment import ExperimentConfig, session_seed
    from app.session import Session

    class _Tap:
        def __init__(self) -> None:
            self.rows: list = []

        def on_reset(self, session) -> None:
            pass

        def on_close(self, session) -> None:
            pass

        def on_step(self, session, record, events) -> None:
            self.rows.append(record.sm)

    tap = _Tap()
    cfg = ExperimentConfig(seed=seed, minutes=minutes, workers=1)
    with Session(cfg.world, seed=session_seed(seed, 1), behaviors=[Avoid(), Wander()],
                 observers=[tap]) as s:
        s.run(minutes=minutes)
    return np.array(tap.rows)


def _old_sparse_row_minima(a, b, m, exclude, ok_a, ok_b):
    """The CMD kernel before the speed-up: the band masked by comparing every lag of a block."""
    from numpy.lib.stride_tricks import sliding_window_view

    from smcl.distance import (
        _BLOCK_ROWS,
        _augmented,
        _bound,
        _exact,
        _sliding_moments,
        _sliding_sum,
    )

    na = a.shape[0] - m + 1
    rows_a, cols_b = np.flatnonzero(ok_a), np.flatnonzero(ok_b)
    d_rows, best_j = np.full(na, np.inf), np.zeros(na, dtype=np.intp)
    shift = 0.5 * (a.mean() + b.mean())
    scale = max(float(np.abs(a - shift).max()), float(np.abs(b - shift).max())) or 1.0
    a64, b64 = (a - shift) / scale, (b - shift) / scale
    sub_a, sub_b = sliding_window_view(a64, m), sliding_window_view(b64, m)
    mu_a, s_a = _sliding_moments(a64, m)
    mu_b, s_b = _sliding_moments(b64, m)
    d_max = 0.0
    if rows_a.size and cols_b.size:
        right_t = _augmented(sub_b[cols_b], _sliding_sum(b64 * b64, m)[cols_b], right=True)
        right_t = right_t.T.copy()
        for r0 in range(0, rows_a.size, _BLOCK_ROWS):
            rows = rows_a[r0 : r0 + _BLOCK_ROWS]
            g = _augmented(sub_a[rows], None, right=False) @ right_t
            worst = cols_b[g.argmin(axis=1)]
            d_max = max(d_max, float(_exact(sub_a, sub_b, rows, worst, m).max()))
            if exclude is not None:
                lag = cols_b[None, :] - rows[:, None]
                g[(lag > exclude[0]) & (lag < exclude[1])] = -np.inf
            best = cols_b[g.argmax(axis=1)]
            best_j[rows] = best
            d_rows[rows] = _exact(sub_a, sub_b, rows, best, m)
        if exclude is not None:
            lag = best_j[rows_a] - rows_a
            d_rows[rows_a[(lag > exclude[0]) & (lag < exclude[1])]] = np.inf
    flat_a, flat_b = ~ok_a, ~ok_b
    d_max = max(d_max, _bound(mu_a[ok_a], s_a[ok_a], mu_b[flat_b], s_b[flat_b]),
                _bound(mu_b[ok_b], s_b[ok_b], mu_a[flat_a], s_a[flat_a]),
                _bound(mu_a[flat_a], s_a[flat_a], mu_b[flat_b], s_b[flat_b]))
    sq = scale * scale
    return d_rows * sq, best_j, d_max * sq


def _old_p_greater(d, mu):
    """The t-test before the speed-up: through ``scipy.stats.ttest_1samp``."""
    import math
    import warnings

    from scipy import stats

    if d.size < 2 or np.ptp(d) == 0.0:
        return 1.0 if float(d.mean()) <= mu else 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p = float(stats.ttest_1samp(d, mu, alternative="greater").pvalue)
    if math.isnan(p):
        return 1.0 if float(d.mean()) <= mu else 0.0
    return p


def _old_sliding_many(spectrum, dims, centers, spans=None):
    """Sliding before the speed-up: one forward and one inverse FFT per center.

    The whole profile of every center; with `spans` (which the matcher now asks for) only the
    entries it asked for are returned, as the new path computes them.
    """
    from scipy import fft

    out = []
    for k, center in enumerate(centers):
        length = center.shape[0]
        c = center - spectrum.shift[dims]
        c_spec = fft.rfft(c[::-1], n=spectrum.n_fft, axis=0)
        full = fft.irfft((spectrum.spectrum[:, dims] * c_spec).sum(axis=1), n=spectrum.n_fft)
        cross = full[length - 1 : spectrum.length]
        win_sq = (spectrum.csum[length:, dims] - spectrum.csum[:-length, dims]).sum(axis=1)
        profile = np.maximum((win_sq + float(np.sum(c * c)) - 2.0 * cross) / length, 0.0)
        out.append(profile if spans is None else profile[spans[k][0] : spans[k][1]])
    return out


@contextmanager
def _old_paths(*, one_thread: bool):
    """The learner with its hot paths as they were (5a70b69); `one_thread`: the kernel on one.

    The CMD kernel of every row against every column in float32 (the band masked by comparing
    every lag of a block), ``d_x`` one dimension at a time, the t-test through
    ``scipy.stats.ttest_1samp``, one FFT pair per stretch.
    """
    import smcl.distance as distance
    import smcl.matching as matching
    import smcl.motif as motif

    def kernel(a, ok_a, columns, start):
        shift = start - columns.start
        exclude = (columns.band[0] + shift, columns.band[1] + shift)
        args = (np.ascontiguousarray(a), np.ascontiguousarray(columns.series), columns.m,
                exclude, ok_a, columns.ok)
        if one_thread:
            with distance.one_blas_thread():
                d_rows, best_j, d_max = _old_sparse_row_minima(*args)
        else:
            d_rows, best_j, d_max = _old_sparse_row_minima(*args)
        finite = np.isfinite(d_rows)
        return d_rows, best_j, float(d_rows[finite].min()) if finite.any() else np.inf, d_max

    def kernels(dims, *, start=0, **_):  # one dimension at a time, as it was
        return [kernel(a, ok_a, columns, start) for a, ok_a, columns, _, _ in dims]

    def quantiles(new, w, dims, m, q):
        return np.array([motif.pair_quantile(new.data[:, k], w.data[:, k], m, q) for k in dims])

    saved = (motif.motif_extrema_many, motif.window_quantiles, matching._p_greater,
             distance._WindowSpectrum.sliding_many)
    motif.motif_extrema_many, motif.window_quantiles = kernels, quantiles
    matching._p_greater = _old_p_greater
    distance._WindowSpectrum.sliding_many = _old_sliding_many
    try:
        yield
    finally:
        (motif.motif_extrema_many, motif.window_quantiles, matching._p_greater,
         distance._WindowSpectrum.sliding_many) = saved


def _timed_run(X: np.ndarray) -> dict:
    """Run a fresh default learner over `X`: CPU and wall time, split by step, its results."""
    import smcl.learner as learner_module
    import smcl.motif as motif

    clock = dict.fromkeys(("detect", "match", "cmd", "kernel", "quantile"), 0.0)
    calls = {"kernel": 0}

    def timed(name, fn, count=lambda *args: 1):
        def run(*args, **kw):
            t0 = time.process_time()
            try:
                return fn(*args, **kw)
            finally:
                clock[name] += time.process_time() - t0
                calls[name] = calls.get(name, 0) + count(*args)
        return run

    real = (learner_module.match_pattern, learner_module.constrained_motif_discovery,
            motif.motif_extrema_many, motif.window_quantiles)
    learner_module.match_pattern = timed("match", real[0])
    learner_module.constrained_motif_discovery = timed("cmd", real[1])
    # a kernel call per dimension and window pair, however many run together
    motif.motif_extrema_many = timed("kernel", real[2], count=len)
    motif.window_quantiles = timed("quantile", real[3])
    try:
        lrn = learner_module.ConceptLearner(LearnerConfig())
        lrn.detector.update = timed("detect", lrn.detector.update)
        c0, t0 = time.process_time(), time.perf_counter()
        events = lrn.process(X)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    finally:
        (learner_module.match_pattern, learner_module.constrained_motif_discovery,
         motif.motif_extrema_many, motif.window_quantiles) = real
    return {"cpu": cpu, "wall": wall, **clock, "kernel_calls": calls["kernel"],
            "learner": lrn, "events": events}


def _compare(x: dict, y: dict) -> str:
    """How the results of two runs differ: the long-term memory, then the events."""
    def concepts(lrn):
        return [(c.id, c.dims, c.n, c.kind, c.occurrences) for c in lrn.long_term]

    a, b = x["learner"], y["learner"]
    same_lm = concepts(a) == concepts(b) and all(
        np.allclose(c.center, d.center, rtol=1e-9, atol=1e-9)
        for c, d in zip(a.long_term, b.long_term, strict=True))
    lm = (f"same long-term memory ({len(a.long_term)} concepts: ids, occurrences, centers "
          f"within 1e-9)" if same_lm else "a different long-term memory")
    ex, ey = x["events"], y["events"]
    differ = [(e, f) for e, f in zip(ex, ey, strict=False) if e != f]
    if len(ex) == len(ey) and not differ:
        return f"{lm}; all {len(ex)} events the same, bit for bit"
    first = differ[0] if differ else (None, None)
    what = (f"first: {type(first[0]).__name__} at t = {first[0].t}" if differ
            else "one run has more events")
    return f"{lm}; {len(differ)} of {len(ex)} events differ ({what})"


def session(seed: int = 0) -> dict:
    """Part 4: the learner on a 10-minute learning session's stream, against its old paths."""
    path = os.environ.get("BENCH_LEARNER_STREAM")
    t0 = time.perf_counter()
    X = np.load(path)["X"] if path else session_stream(seed)
    world_s = time.perf_counter() - t0
    ours = _timed_run(X)
    with _old_paths(one_thread=True):
        old_one = _timed_run(X)
    with _old_paths(one_thread=False):
        old = _timed_run(X)
    stream_s = X.shape[0] / RATE_HZ
    lrn = ours["learner"]
    source = (f"recorded stream {path}" if path else
              f"experiment seed {seed}, session 1 (Avoid + Wander; world {world_s:.1f} s)")
    print(f"learner on a learning session's stream: {source}, {X.shape[0]} samples x "
          f"{X.shape[1]} dims = {stream_s:.0f} s at {RATE_HZ:.0f} Hz")
    print(f"  {'':38s} {'CPU s':>6s} {'wall s':>7s} {'x real time (CPU, wall)':>24s}")
    for name, run in (("ours", ours), ("old paths, OpenBLAS default threads", old),
                      ("old paths, one BLAS thread", old_one)):
        print(f"  {name:38s} {run['cpu']:6.2f} {run['wall']:7.2f} "
              f"{stream_s / run['cpu']:14.0f}x {stream_s / run['wall']:6.0f}x")
    met = stream_s / ours["cpu"] >= TARGET_RTF and stream_s / ours["wall"] >= TARGET_RTF
    print(f"  target {TARGET_RTF:.0f}x real time (<= {stream_s / TARGET_RTF:.0f} s): "
          f"{'met' if met else 'NOT met'}; old paths / ours: "
          f"{old['cpu'] / ours['cpu']:.2f}x CPU, {old['wall'] / ours['wall']:.2f}x wall "
          f"(default threads), {old_one['cpu'] / ours['cpu']:.2f}x CPU (one thread)")
    print(f"  change points {lrn.stats['change_points']} ({lrn.stats['windows']} acted on), "
          f"CMD calls {lrn.stats['cmd_calls']} ({ours['kernel_calls']} kernel calls), "
          f"long-term concepts {len(lrn.long_term)}")
    for name, run in (("ours", ours), ("old, default threads", old)):
        rest = run["cpu"] - run["detect"] - run["match"] - run["cmd"]
        print(f"  CPU split, {name:20s}: detector {run['detect']:.2f} s, matching "
              f"{run['match']:.2f} s, CMD {run['cmd']:.2f} s (kernel {run['kernel']:.2f} s, "
              f"d_x quantiles {run['quantile']:.2f} s), rest {rest:.2f} s")
    print(f"  against the old paths on one thread: {_compare(ours, old_one)}")
    print(f"  old paths, default threads against one: {_compare(old, old_one)}")
    return {"samples": int(X.shape[0]), "world_s": world_s,
            **{f"{k}_{name}": run[k] for name, run in (("ours", ours), ("old", old),
                                                       ("old_one", old_one))
               for k in ("cpu", "wall", "detect", "match", "cmd", "kernel", "quantile")}}


PAPER_READINGS = (
    {},
    {"cmd_metric": "squared"},
    {"extension": "mean"},
    {"combine": "intersect"},
    {"max_seeds": 8},
    {"flat_tol": 0.0},
    {"count_repeats": True},
    {"match_ties": "unique"},
    {"match_stretches": (0.0,)},
    {"cmd_all_windows": True},
    {"trivial": "flat"},
    {"locality": "window"},
    {"memory_order": "long_first"},
)


def _types_and_label(stream, concept):
    """The planted types each occurrence overlaps, and the most frequent of them (or None)."""
    types = [frozenset(stream.types_overlapping(a, b)) for a, b in concept.occurrences]
    counts: dict = {}
    for t in types:
        for name in t:
            counts[name] = counts.get(name, 0) + 1
    return types, (max(counts, key=counts.get) if counts else None)


def recovered(stream, lrn) -> bool:
    """One long-term concept per sensorimotor type, each >= 90 % pure, nothing else learned."""
    sm_types = sorted(t for t, k in stream.kinds.items() if k == "sensorimotor")
    labels = []
    for concept in lrn.long_term + lrn.short_term:
        types, label = _types_and_label(stream, concept)
        if label is None or stream.kinds[label] != "sensorimotor":
            return False
        if any(concept is c for c in lrn.long_term):
            if sum(t == frozenset({label}) for t in types) < 0.9 * len(types):
                return False
            labels.append(label)
    return sorted(labels) == sm_types


def ablation(seeds=range(6)) -> dict:
    """Part 5: each switch's paper reading, one at a time, on planted streams."""
    from smcl.learner import ConceptLearner

    streams = [planted_motifs(l_min=40, n_occurrences=10, seed=s) for s in seeds]
    out = {}
    print(f"paper readings, one at a time (planted, l_min 40, seeds {list(seeds)}):")
    for change in PAPER_READINGS:
        ok = 0
        for stream in streams:
            lrn = ConceptLearner(LearnerConfig(l_min=40, **change))
            lrn.process(stream.X)
            ok += recovered(stream, lrn)
        name = ", ".join(f"{k}={v!r}" for k, v in change.items()) or "defaults"
        out[name] = ok
        print(f"  {name:32s} {ok} of {len(streams)} streams recovered", flush=True)
    return out


def main() -> None:
    kernel()
    learner()
    session()
    if os.environ.get("BENCH_LEARNER_ABLATION"):
        ablation()


if __name__ == "__main__":
    main()
