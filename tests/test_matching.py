import warnings

import numpy as np
import pytest
from naive import naive_match

from smcl.concept import Concept
from smcl.errors import InputError
from smcl.matching import match_pattern


def _concept(cid, center, dims, mu):
    return Concept(id=cid, center=center, dims=dims, mu=mu, sigma=0.0, n=2)


@pytest.mark.parametrize("stretches", [(0.0,), (-0.1, -0.05, 0.0, 0.05, 0.1)])
@pytest.mark.parametrize("seed", range(6))
def test_matcher_agrees_with_naive(seed, stretches):
    rng = np.random.default_rng(seed)
    window = rng.standard_normal((300, 4))
    concepts = []
    for cid in range(4):
        length = int(rng.integers(5, 120))
        dims = tuple(sorted(rng.choice(4, size=int(rng.integers(1, 5)), replace=False)))
        start = int(rng.integers(0, 300 - length))
        noise = rng.uniform(0, 1.5)
        center = window[start : start + length, list(dims)] + noise * rng.standard_normal(
            (length, len(dims))
        )
        concepts.append(_concept(cid, center, dims, mu=rng.uniform(0.5, 3) * len(dims)))
    result = match_pattern(window, concepts, level=0.05, stretches=stretches)
    expected = naive_match(window, [(c.center, c.dims, c.mu) for c in concepts], 0.05, stretches)
    assert len(result.candidates) == len(expected)
    for cand, (offset, dist, p, ok) in zip(result.candidates, expected, strict=True):
        assert cand.offset == offset
        assert cand.distance == pytest.approx(dist)
        assert cand.p_value == pytest.approx(p)
        assert cand.accepted == ok
    assert result.n_accepted == sum(e[3] for e in expected)
    if result.n_accepted:
        rel = [e[1] / c.mu if e[3] else np.inf for e, c in zip(expected, concepts, strict=True)]
        assert result.concept.id == concepts[int(np.argmin(rel))].id
    else:
        assert result.concept is None


def test_a_noisy_copy_matches_and_an_unrelated_concept_does_not():
    rng = np.random.default_rng(1)
    t = np.arange(400)
    window = np.c_[np.sin(t / 9.0), np.cos(t / 5.0)] + 0.05 * rng.standard_normal((400, 2))
    pattern = np.c_[np.sin(t[100:220] / 9.0), np.cos(t[100:220] / 5.0)]
    good = _concept(0, pattern, (0, 1), mu=2 * 2 * 0.05**2)  # mu of two noisy copies
    bad = _concept(1, np.full((120, 2), 3.0), (0, 1), mu=0.05)
    result = match_pattern(window, [bad, good], level=0.05)
    assert result.concept is good and result.n_accepted == 1
    assert abs(result.candidate.offset - 100) <= 1
    assert not result.candidates[0].accepted and result.candidates[0].p_value < 1e-6


def test_ties_best_or_unique():
    window = np.zeros((50, 1))
    window[10:20, 0] = 1.0
    a = _concept(0, np.ones((10, 1)), (0,), mu=0.5)
    b = _concept(1, np.ones((10, 1)) * 0.9, (0,), mu=0.5)
    best = match_pattern(window, [a, b], level=0.05)
    assert best.ambiguous and best.concept is a  # exact copy: distance 0
    unique = match_pattern(window, [a, b], level=0.05, ties="unique")
    assert unique.ambiguous and unique.concept is None


def test_constant_distances_pass_iff_not_above_mu():
    window = np.ones((30, 1))
    assert match_pattern(window, [_concept(0, np.zeros((5, 1)), (0,), 1.0)], level=0.05).concept
    assert not match_pattern(window, [_concept(0, np.zeros((5, 1)), (0,), 0.9)], level=0.05).concept


def test_concepts_longer_than_the_window_are_skipped_and_bad_windows_rejected():
    long = _concept(0, np.zeros((40, 1)), (0,), 1.0)
    assert match_pattern(np.zeros((30, 1)), [long], level=0.05).candidates == ()
    with pytest.raises(InputError):
        match_pattern(np.full((30, 1), np.nan), [long], level=0.05)
    with pytest.raises(InputError):
        match_pattern(np.zeros(30), [long], level=0.05)
    with pytest.raises(InputError):
        match_pattern(np.zeros((30, 1)), [long], level=0.05, ties="first")


def test_a_time_stretched_copy_matches_at_its_stretch():
    from smcl.matching import resample

    rng = np.random.default_rng(2)
    t = np.arange(100)
    pattern = np.c_[np.exp(-0.5 * ((t - 40) / 8.0) ** 2), np.exp(-0.5 * ((t - 65) / 6.0) ** 2)]
    window = np.zeros((400, 2))
    fast = resample(pattern, 110)  # the same interaction, 10 % slower
    window[150:260] = fast + 0.01 * rng.standard_normal((110, 2))
    concept = _concept(0, pattern, (0, 1), mu=2 * 2 * 0.01**2)
    assert match_pattern(window, [concept], level=0.05).concept is None  # paper: misaligned
    result = match_pattern(window, [concept], level=0.05, stretches=(-0.1, 0.0, 0.1))
    assert result.concept is concept
    assert result.candidate.stretch == pytest.approx(0.1) and result.candidate.length == 110
    assert abs(result.candidate.offset - 150) <= 1


def test_resample_is_linear_interpolation_with_the_ends_kept():
    from naive import naive_resample

    from smcl.matching import resample

    rng = np.random.default_rng(0)
    x = rng.standard_normal((17, 3))
    for target in (1, 2, 9, 17, 40):
        np.testing.assert_allclose(resample(x, target), naive_resample(x, target), atol=1e-12)
    np.testing.assert_array_equal(resample(x, 30)[[0, -1]], x[[0, -1]])


def test_around_restricts_the_match_to_the_change_points_neighbourhood():
    rng = np.random.default_rng(3)
    t = np.arange(600)
    window = 0.05 * rng.standard_normal((600, 2))
    pattern = np.c_[np.sin(t[:80] / 6.0), np.cos(t[:80] / 4.0)]
    window[50:130] += pattern  # the only copy, far from the middle (300)
    concept = _concept(0, pattern, (0, 1), mu=2 * 2 * 0.05**2)
    anywhere = match_pattern(window, [concept], level=0.05)
    assert anywhere.concept is concept and abs(anywhere.candidate.offset - 50) <= 1
    near = match_pattern(window, [concept], level=0.05, around=(290, 310))
    assert near.concept is None
    # every candidate offset overlaps the neighbourhood
    cand = near.candidates[0]
    assert cand.offset < 310 and cand.offset + cand.length > 290
    window[260:340] += pattern  # a second copy covering the middle
    again = match_pattern(window, [concept], level=0.05, around=(290, 310))
    assert again.concept is concept and abs(again.candidate.offset - 260) <= 1


@pytest.mark.parametrize("seed", range(8))
def test_the_t_test_is_scipys_to_the_bit(seed):
    """`_p_greater` does ttest_1samp's arithmetic without its wrappers: the same p-values."""
    from scipy import stats

    from smcl.matching import _p_greater

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 400))
    d = rng.gamma(rng.uniform(0.2, 3), rng.uniform(1e-6, 50), size=n)
    for mu in (0.0, float(d.mean()), float(d.mean()) * rng.uniform(0.5, 2), 1e3):
        assert _p_greater(d, mu) == float(stats.ttest_1samp(d, mu, alternative="greater").pvalue)
    near = np.full(n, 7.0) + np.arange(n) * 1e-15  # near-constant: scipy warns, same p
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        expected = float(stats.ttest_1samp(near, 7.0, alternative="greater").pvalue)
    assert _p_greater(near, 7.0) == expected


def test_several_centers_slide_as_each_one_alone():
    """The batched FFT of a concept's stretches gives `sliding`'s numbers bit for bit."""
    from smcl.distance import _WindowSpectrum
    from smcl.matching import stretched

    rng = np.random.default_rng(5)
    window = np.cumsum(rng.standard_normal((700, 5)), axis=0)
    spectrum = _WindowSpectrum(window)
    for dims in ([0], [1, 3], [0, 2, 4]):
        center = window[100:230, dims] + 0.1 * rng.standard_normal((130, len(dims)))
        centers = [stretched(center, s) for s in (-0.1, -0.05, 0.0, 0.05, 0.1)]
        together = spectrum.sliding_many(dims, centers)
        for c, profile in zip(centers, together, strict=True):
            np.testing.assert_array_equal(profile, spectrum.sliding(dims, c))
        # offsets in spans: those entries of the whole profiles
        spans = [(0, 1), (17, 300), (250, 571), (0, 570), (400, 401)]
        spans = [(lo, min(hi, 700 - c.shape[0] + 1)) for (lo, hi), c in zip(spans, centers,
                                                                          strict=True)]
        some = spectrum.sliding_many(dims, centers, spans=spans)
        for (lo, hi), profile, whole in zip(spans, some, together, strict=True):
            assert profile.tobytes() == whole[lo:hi].tobytes()


def test_stretched_centers_kept_by_their_bytes_are_stretched_s():
    """The stretched centers matching keeps per center: `stretched`'s arrays (the center itself
    at its own length, whatever its memory order), for a center met again, for a new one with
    the same values, in F order, and after a change of one value."""
    from smcl.matching import _stretched_all, stretched

    rng = np.random.default_rng(6)
    center = rng.standard_normal((130, 2))
    stretches = (-0.1, -0.05, 0.0, 0.05, 0.1)
    changed = center.copy()
    changed[7, 1] += 1e-12
    for c in (center, center, center.copy(), np.asfortranarray(center), changed):
        for got, s in zip(_stretched_all(c, stretches), stretches, strict=True):
            want = stretched(c, s)
            if s == 0.0:
                assert got is c
            else:
                assert got.tobytes() == want.tobytes() and got.strides == want.strides
                assert not got.flags.writeable


def test_a_shared_spectrum_matches_as_one_built_per_memory():
    """`match_pattern` over a spectrum built once for two memories: the same results, bit for
    bit."""
    from smcl.distance import _WindowSpectrum

    rng = np.random.default_rng(11)
    window = np.cumsum(rng.standard_normal((600, 4)), axis=0)
    memories = [
        [_concept(0, window[50:170, [0, 2]] + 0.05, (0, 2), 0.5),
         _concept(1, window[300:420, [1]] - 0.1, (1,), 0.2)],
        [_concept(2, window[200:330, [0, 1, 3]], (0, 1, 3), 0.1)],
    ]
    spectrum = _WindowSpectrum(window)
    for concepts in memories:
        for kw in ({}, {"stretches": (-0.1, 0.0, 0.1), "around": (250, 350)}):
            alone = match_pattern(window, concepts, level=0.05, **kw)
            shared = match_pattern(window, concepts, level=0.05, spectrum=spectrum, **kw)
            assert shared == alone
