"""Change point discovery (RSST): speed, detection beside peers, and cost per sample.

Run with ``python -m bench change_point``. Everything is measured in this run on the same
10-dimensional signal, ``smcl.datasets.planted_changes`` (level, frequency, amplitude and trend
changes in 5 active dimensions, 3 silent, 2 noise-only; noise sigma = 0.05), unless said.
Set ``SMCL_BENCH_LONG=1`` to also stream 1e6 samples through ``RSST.update`` (minutes), and
``SMCL_BENCH_OLD=FILE`` to time another version of ``smcl/change_point.py`` in the same run
(e.g. ``git show 5a70b69:smcl/change_point.py > /tmp/cp_old.py``), best of the same number of
runs, interleaved with ours. Timings are best-of-N wall-clock rates; the CPU time of the best
run and the load average are printed beside them (the machine is shared).
"""

import importlib.util
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from smcl.change_point import RSST, ChangeDetector, rsst
from smcl.config import LearnerConfig
from smcl.datasets.changes import KINDS, change_f1, planted_changes, stationary_noise

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import naive  # noqa: E402

TOL = 12
SEED = 0
T_MAIN = 3000
TARGET_STREAM, TARGET_BATCH = 10_000, 40_000


def signal(T, seed=SEED, **kw):
    return planted_changes(T, 10, n_changes=max(1, min(T // 250, (T - 1) // 121 - 1)),
                           seed=seed, **kw)


def rate(n, seconds):
    return n / seconds if seconds > 0 else float("inf")


def time_stream(X, config, make=RSST):
    r = make(config)
    t0 = time.perf_counter()
    for x in X:
        r.update(x)
    return rate(len(X), time.perf_counter() - t0)


def time_batch(X, config, repeat=3, **kw):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        rsst(X, config, **kw)
        best = min(best, time.perf_counter() - t0)
    return rate(len(X), best)


def best_of(runs, repeat):
    """Run each named callable `repeat` times, interleaved; return {name: (wall, cpu)} of
    each one's fastest run (CPU time: the whole process, every thread)."""
    best = {name: (float("inf"), 0.0) for name in runs}
    for _ in range(repeat):
        for name, run in runs.items():
            w0, c0 = time.perf_counter(), time.process_time()
            run()
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            if wall < best[name][0]:
                best[name] = (wall, cpu)
    return best


def load_old():
    """The module named by SMCL_BENCH_OLD (another version of smcl/change_point.py), or None."""
    path = os.environ.get("SMCL_BENCH_OLD")
    if not path:
        return None
    spec = importlib.util.spec_from_file_location("change_point_old", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def detect(X, config):
    return [cp.t for cp in ChangeDetector(config).process(X)]


def pelt_f1(X, truth):
    """ruptures Pelt, l2 cost; the penalty is tuned on this very signal (an oracle, generous)."""
    import ruptures as rpt

    sigma = np.median(np.abs(np.diff(X, axis=0)), axis=0) / (0.6745 * np.sqrt(2))
    base = np.log(len(X)) * float(np.sum(sigma**2))
    algo = rpt.Pelt(model="l2", min_size=5, jump=5).fit(X)
    best = None
    for factor in (1, 4, 16, 64, 256, 1024, 4096, 16384):
        found = algo.predict(pen=factor * base)[:-1]
        score = change_f1(truth, found, TOL)
        if best is None or score[2] > best[1][2]:
            best = (factor, score, len(found))
    return best


def clasp_f1(X, truth):
    """claspy's streaming ClaSP, one segmenter per dimension, change points pooled (+-TOL)."""
    from claspy.streaming.segmentation import StreamingClaSPSegmentation

    pooled = []
    for dim in range(X.shape[1]):
        if np.ptp(X[:, dim]) == 0:
            continue  # a silent dimension: nothing to segment (z-normalisation would divide by 0)
        seg = StreamingClaSPSegmentation(n_timepoints=1000, n_warmup=300, log_cps=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for v in X[:, dim]:
                seg.update(float(v))
        pooled.extend(int(c) for c in seg.change_points)
    merged = []
    for cp in sorted(pooled):
        if not merged or cp - merged[-1] > TOL:
            merged.append(cp)
    return change_f1(truth, merged, TOL), len(merged)


def main():
    default, exact, paper = (LearnerConfig(), LearnerConfig(shape_stride=1),
                             LearnerConfig(rsst_variant="paper"))
    X, truth = signal(T_MAIN)
    print(f"signal: planted_changes({T_MAIN}, 10 dims), {len(truth)} changes, noise 0.05, "
          f"seed {SEED}; tolerance +-{TOL} samples")

    print("\n-- throughput on that signal (samples/s, all 10 dimensions; best of N runs)")
    load = os.getloadavg()
    old = load_old()
    T = len(X)
    runs = {
        "batch": lambda: rsst(X, default),
        "batch serial": lambda: rsst(X, default, workers=1),
        "batch exact": lambda: rsst(X, exact),
        "batch exact serial": lambda: rsst(X, exact, workers=1),
    }
    if old is not None:
        runs["old batch"] = lambda: old.rsst(X, default)
        runs["old batch exact"] = lambda: old.rsst(X, exact)
    times = best_of(runs, repeat=7)
    streams = {"stream": (default, RSST), "stream exact": (exact, RSST),
               "detector": (default, ChangeDetector)}
    if old is not None:
        streams["old stream"] = (default, old.RSST)
        streams["old detector"] = (default, old.ChangeDetector)
    stream_rate = {name: 0.0 for name in streams}
    for _ in range(3):  # best of 3, interleaved
        for name, (config, make) in streams.items():
            stream_rate[name] = max(stream_rate[name], time_stream(X, config, make))
    n_naive = 300
    t0 = time.perf_counter()
    naive.naive_rsst(X[:n_naive], exact)
    t_naive = rate(n_naive, time.perf_counter() - t0)

    def row(name, label, target=None):
        wall, cpu = times[name]
        text = (f"{label:44s} {rate(T, wall):9.0f}   wall {wall * 1e3:6.1f} ms, "
                f"CPU {cpu * 1e3:6.1f} ms")
        if target:
            text += f"   target {target}: {'met' if rate(T, wall) >= target else 'NOT met'}"
        print(text)
        return rate(T, wall)

    t_batch = row("batch", "batch rsst(), stride 4 (default, 2 threads)", TARGET_BATCH)
    t_serial = row("batch serial", "batch rsst(workers=1), stride 4 (serial)")
    t_batch_x = row("batch exact", "batch rsst(), stride 1 (exact, 2 threads)")
    row("batch exact serial", "batch rsst(workers=1), stride 1 (exact)")
    if old is not None:
        t_old = row("old batch", f"SMCL_BENCH_OLD rsst(), stride 4 ({Path(old.__file__).name})")
        row("old batch exact", "SMCL_BENCH_OLD rsst(), stride 1")
    t_stream, t_stream_x = stream_rate["stream"], stream_rate["stream exact"]
    print(f"{'streaming RSST.update, stride 4 (default)':44s} {t_stream:9.0f}   "
          f"target {TARGET_STREAM}: {'met' if t_stream >= TARGET_STREAM else 'NOT met'}")
    print(f"{'streaming RSST.update, stride 1 (exact)':44s} {t_stream_x:9.0f}")
    print(f"{'streaming ChangeDetector.update (the learner)':44s} {stream_rate['detector']:9.0f}")
    if old is not None:
        print(f"{'SMCL_BENCH_OLD RSST.update, stride 4':44s} {stream_rate['old stream']:9.0f}")
        print(f"{'SMCL_BENCH_OLD ChangeDetector.update':44s} "
              f"{stream_rate['old detector']:9.0f}")
    print(f"{'naive reference (loops, full SVD), exact':44s} {t_naive:9.1f}")
    print(f"ratios: batch 2 threads / serial {t_batch / t_serial:.2f}x wall for "
          f"{times['batch'][1] / times['batch serial'][1]:.2f}x the CPU time; "
          f"batch/naive {t_batch_x / t_naive:.0f}x (exact), {t_batch / t_naive:.0f}x (default); "
          f"stream/naive {t_stream_x / t_naive:.0f}x (exact)")
    if old is not None:
        print(f"ratios against SMCL_BENCH_OLD: batch {t_batch / t_old:.2f}x "
              f"(serial {t_serial / t_old:.2f}x), stream "
              f"{t_stream / stream_rate['old stream']:.2f}x")
    ours = rsst(X, default)
    print(f"threaded == serial, bit for bit: {np.array_equal(ours, rsst(X, default, workers=1))}")
    if old is not None:
        found = [(cp.t, cp.dims) for cp in ChangeDetector(default).process(X)]
        found_old = [(cp.t, cp.dims) for cp in old.ChangeDetector(default).process(X)]
        print(f"against SMCL_BENCH_OLD: batch scores differ by at most "
              f"{np.abs(ours - old.rsst(X, default)).max():.1e}; announcements (t, dims) "
              f"{'identical' if found == found_old else 'DIFFERENT'} ({len(found)} changes)")
    print(f"load average before / after: {load[0]:.2f} / {os.getloadavg()[0]:.2f} "
          f"({os.cpu_count()} CPUs)")
    silent = np.zeros_like(X)
    silent[:, 8:] = np.round(X[:, 8:] * 4) / 4  # two quantised motor-like channels, rest silent
    print(f"same length, 8 silent + 2 piecewise-constant dims (an e-puck far from objects): "
          f"stream {time_stream(silent, default):.0f}, batch {time_batch(silent, default):.0f}")

    print("\n-- detection on that signal (precision / recall / F1 within +-12 samples)")
    rows = [("smcl RSST (default)", detect(X, default)),
            ("smcl RSST, shape_stride 1 (exact)", detect(X, exact)),
            ("paper's RSST reading", detect(X, paper))]
    for name, found in rows:
        p, r, f = change_f1(truth, found, TOL)
        print(f"{name:40s} P {p:.2f}  R {r:.2f}  F1 {f:.3f}  ({len(found)} found)")
    ours, ours_exact = rows[0][1], rows[1][1]
    same = sum(any(abs(a - b) <= 2 for b in ours_exact) for a in ours)
    print(f"stride 4 vs exact: {same} of {len(ours)} detections within 2 samples of an exact one "
          f"({len(ours_exact)} exact)")
    t0 = time.perf_counter()
    factor, (p, r, f), n = pelt_f1(X, truth)
    print(f"{'ruptures Pelt l2 (pen tuned: ' + str(factor) + 'x BIC)':40s} P {p:.2f}  R {r:.2f}  "
          f"F1 {f:.3f}  ({n} found; offline, {time.perf_counter() - t0:.1f} s for the grid)")
    t0 = time.perf_counter()
    (p, r, f), n = clasp_f1(X, truth)
    print(f"{'claspy StreamingClaSP, per dim, pooled':40s} P {p:.2f}  R {r:.2f}  F1 {f:.3f}  "
          f"({n} found; online, {time.perf_counter() - t0:.1f} s)")

    Xl, tl = planted_changes(T_MAIN, 10, n_changes=12, kinds=("level",), seed=SEED)
    p, r, f = change_f1(tl, detect(Xl, default), TOL)
    factor, (pp, pr, pf), n = pelt_f1(Xl, tl)
    print(f"level changes only (l2's home ground): ours F1 {f:.3f} (P {p:.2f} R {r:.2f}); "
          f"Pelt l2 F1 {pf:.3f} (P {pp:.2f} R {pr:.2f}, pen {factor}x BIC)")

    print("\n-- ours per kind of change (3 seeds x 3000 samples, 12 changes each), and noise")
    for kinds in [(k,) for k in KINDS]:
        scores = []
        for seed in (1, 2, 3):
            Xk, tk = planted_changes(3000, 10, n_changes=12, kinds=kinds, seed=seed)
            scores.append(change_f1(tk, detect(Xk, default), TOL))
        p, r, f = np.mean(scores, axis=0)
        print(f"{kinds[0]:10s} P {p:.2f}  R {r:.2f}  F1 {f:.3f}")
    for noise in (0.05, 0.1):
        Xs, _ = stationary_noise(10_000, 10, noise=noise, seed=4)
        n = len(detect(Xs, default))
        print(f"false alarms on 10,000 stationary samples, noise {noise}: {n} "
              f"({n / 10:.2f} per 1000 samples; paper's reading: {len(detect(Xs, paper))})")

    print("\n-- cost per sample (same generator, default config)")
    # best of several runs for the short streams (a shared machine's hiccups dominate them)
    for T in (1_000, 1_000_000):
        XT, _ = signal(T, seed=5)
        dt = 1e6 / time_batch(XT, default, repeat=5 if T < 100_000 else 1)
        print(f"batch rsst(), T = {T:>9,}: {dt:8.1f} us/sample")
    long = os.environ.get("SMCL_BENCH_LONG") == "1"
    for T in ((1_000, 1_000_000) if long else (1_000, 20_000)):
        XT, _ = signal(T, seed=5)
        dt = min(1e6 / time_stream(XT, default) for _ in range(3 if T < 100_000 else 1))
        print(f"streaming update(), T = {T:>9,}: {dt:8.1f} us/sample")
    if not long:
        print("(streaming T = 1e6 takes minutes: SMCL_BENCH_LONG=1 python -m bench change_point)")


if __name__ == "__main__":
    main()
