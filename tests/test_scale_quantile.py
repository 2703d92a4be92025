"""CMD's d_x as a quantile of the pair distances (`LearnerConfig.scale_quantile`)."""

import numpy as np
import pytest

from smcl import ConfigError, LearnerConfig
from smcl.distance import _sparse_row_minima
from smcl.motif import QUANTILE_LATTICE, pair_quantile


def _walks(n=900, seed=0):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(size=n)) * 0.05, np.cumsum(rng.normal(size=n)) * 0.05


def test_pair_quantile_is_the_quantile_of_the_lattice_pairs():
    a, b = _walks()
    m = 24
    starts_a = np.unique(np.linspace(0, a.size - m, QUANTILE_LATTICE).round().astype(int))
    starts_b = np.unique(np.linspace(0, b.size - m, QUANTILE_LATTICE).round().astype(int))
    d = [np.mean((a[i:i + m] - b[j:j + m]) ** 2) for i in starts_a for j in starts_b]
    for q in (0.5, 0.9, 0.97, 1.0):
        assert pair_quantile(a, b, m, q) == pytest.approx(np.quantile(d, q), rel=1e-12)


def test_the_lattice_maximum_is_close_to_the_kernels_exact_maximum():
    a, b = _walks()
    m = 24
    ok = np.ones(a.size - m + 1, dtype=bool)
    exact = _sparse_row_minima(a, b, m, None, ok, ok)[2]
    approx = pair_quantile(a, b, m, 1.0)
    assert approx <= exact * (1 + 1e-6) and approx >= 0.9 * exact
    # a few extreme pairs (a spin against cruising) set the maximum, not the 0.97-quantile
    rng = np.random.default_rng(1)
    t = np.arange(2400)  # a window's length at the paper's sizes; a sensor-like level
    a = 0.5 + 0.3 * np.sin(t / 40.0) + rng.normal(0, 0.02, t.size)
    b = 0.5 + 0.3 * np.sin(t / 55.0) + rng.normal(0, 0.02, t.size)
    spiky = a.copy()
    spiky[100:120] = 5.0  # 1.8 % of the subsequences touch it
    assert pair_quantile(spiky, b, m, 1.0) > 10 * pair_quantile(spiky, b, m, 0.97)


def test_scale_quantile_is_validated_and_defaults_below_the_papers_maximum():
    assert 0 < LearnerConfig().scale_quantile < 1
    assert LearnerConfig(scale_quantile=1.0).scale_quantile == 1.0
    for bad in (0, -0.5, 1.5, "max", float("nan")):
        with pytest.raises(ConfigError, match="scale_quantile"):
            LearnerConfig(scale_quantile=bad)
