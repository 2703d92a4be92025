"""The benchmarks' own machinery: the old paths they compare against still run the learner."""

from bench.bench_learner import _old_paths, _timed_run
from smcl.datasets.motifs import planted_motifs


def test_the_old_paths_run_the_learner_to_the_same_kind_of_result():
    stream = planted_motifs(n_types=2, n_occurrences=6, seed=3)
    ours = _timed_run(stream.X)
    with _old_paths(one_thread=True):
        old = _timed_run(stream.X)
    for run in (ours, old):
        stats = run["learner"].stats
        # matching (the old FFT path), CMD (the old kernel) and promotion all ran
        assert stats["matches_short"] + stats["matches_long"] > 0
        assert stats["cmd_calls"] > 0 and run["kernel_calls"] > 0
        assert len(run["learner"].long_term) >= 1
        assert run["cpu"] > 0 and run["match"] > 0 and run["cmd"] > 0
