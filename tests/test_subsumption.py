import numpy as np
import pytest

from smcl.concept import Concept
from smcl.subsumption import find_subsumed, merge_subsumed


def series(length, seed, dims=2):
    rng = np.random.default_rng(seed)
    t = np.arange(length)[:, None]
    return np.sin(t / (7 + 3 * np.arange(dims)) + rng.uniform(0, 6, dims)) + 0.5


def concept(cid, center, dims, mu=0.01, n=4, occ=()):
    return Concept(id=cid, center=center, dims=dims, mu=mu, sigma=1e-4, n=n,
                   occurrences=list(occ))


def test_a_piece_of_a_longer_concept_is_subsumed_and_folded_into_it():
    whole_c = series(300, 0, dims=3)
    whole = concept(1, whole_c, (0, 4, 8), n=6, occ=[(1000, 1300), (5000, 5300)])
    rng = np.random.default_rng(1)
    piece = whole_c[100:220, [0, 2]] + rng.normal(0, 0.02, (120, 2))
    part = concept(2, piece, (0, 8), mu=0.003, occ=[(2100, 2220)])
    other = concept(3, series(150, 5, dims=2), (0, 8), mu=0.003)  # another shape entirely
    wrong_dims = concept(4, whole_c[100:220, [0, 1]], (0, 9), mu=0.003)  # 9 is not whole's
    assert find_subsumed([whole, part, other, wrong_dims], n_dims=10) == {2: 1}
    kept, merged = merge_subsumed([whole, part, other, wrong_dims], n_dims=10)
    assert merged == {2: 1} and [c.id for c in kept] == [1, 3, 4]
    assert kept[0].occurrences == [(1000, 1300), (2100, 2220), (5000, 5300)]
    assert whole.occurrences == [(1000, 1300), (5000, 5300)]  # the originals are untouched


def test_chains_fold_into_the_outermost_and_equal_lengths_never_hold_each_other():
    big = series(400, 2, dims=1)
    a = concept(1, big, (3,))
    b = concept(2, big[50:250].copy(), (3,), mu=1e-3)
    c = concept(3, big[100:180].copy(), (3,), mu=1e-3)
    twin = concept(4, big.copy(), (3,))
    kept, merged = merge_subsumed([a, b, c, twin], n_dims=5)
    assert merged == {2: 1, 3: 1} and sorted(k.id for k in kept) == [1, 4]


def test_a_part_that_does_not_fit_within_its_own_mu_is_kept():
    whole_c = series(300, 0, dims=1)
    rng = np.random.default_rng(3)
    noisy = whole_c[100:220] + rng.normal(0, 0.3, (120, 1))
    part = concept(2, noisy, (0,), mu=1e-4)  # claims to be far tighter than it fits
    assert find_subsumed([concept(1, whole_c, (0,)), part], n_dims=1) == {}


def test_a_part_ratio_folds_pieces_and_keeps_near_equals_apart():
    big = series(400, 2, dims=1)
    whole = concept(1, big, (3,))
    near_equal = concept(2, big[20:380].copy(), (3,), mu=1e-3)  # 0.9 of the whole
    piece = concept(3, big[100:220].copy(), (3,), mu=1e-3)       # 0.3 of it
    everything = [whole, near_equal, piece]
    assert find_subsumed(everything, n_dims=5) == {2: 1, 3: 1}
    assert find_subsumed(everything, n_dims=5, part_ratio=0.7) == {3: 1}
    kept, merged = merge_subsumed(everything, n_dims=5, part_ratio=0.7)
    assert merged == {3: 1} and [c.id for c in kept] == [1, 2]
    for bad in (0, 1.5, -0.2, True, "0.7"):
        with pytest.raises(ValueError, match="part_ratio"):
            find_subsumed(everything, n_dims=5, part_ratio=bad)


# ---------------------------------------------------------------- parts found on exemplars
def lived(pattern, start, stop, seed, margin=20, noise=0.01):
    """An exemplar: pattern[start - margin : stop + margin] (8 sensors, 2 motors) plus noise."""
    rng = np.random.default_rng(seed)
    piece = pattern[max(0, start - margin):stop + margin]
    return piece + rng.normal(0, noise, piece.shape)


def pattern(length, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(length)[:, None]
    return np.clip(np.sin(t / rng.uniform(6, 14, 10) + rng.uniform(0, 6, 10)), 0, None)


def with_exemplars(cid, length, exemplars):
    return Concept(id=cid, center=np.zeros((length, 2)), dims=(0, 8), mu=0.01, sigma=1e-3,
                   n=len(exemplars), exemplars=exemplars)


@pytest.fixture
def memory():
    long, elsewhere = pattern(400, 0), pattern(400, 9)
    # the whole's instances agree more closely than the part's: the part fits in them better
    # than among its own
    whole = with_exemplars(1, 300, [lived(long, 50, 350, s, noise=0.003) for s in range(4)])
    part = with_exemplars(2, 120, [lived(long, 150, 270, 10 + s) for s in range(4)])
    other = with_exemplars(3, 120, [lived(elsewhere, 150, 270, 20 + s) for s in range(4)])
    return whole, part, other


def test_a_concept_whose_instances_lie_inside_a_longer_ones_is_its_part(memory):
    from smcl.subsumption import find_parts

    whole, part, other = memory
    assert find_parts([whole, part, other], 8) == {2: (1,)}
    # a whole is clearly longer: at 0.3 a 120-sample part needs a whole of 400 or more
    assert find_parts([whole, part, other], 8, length_ratio=0.3) == {}
    # a part fits in its whole at least as well as among its own exemplars only up to noise
    assert find_parts([whole, part, other], 8, containment=1e-3) == {}
    # one exemplar says nothing about how alike a concept's instances are: never a part
    single = with_exemplars(2, 120, part.exemplars[:1])
    assert find_parts([whole, single], 8) == {}
    # a piece may belong to several wholes, the one it fits best first: a noisier copy of the
    # whole holds it too, less closely
    rng = np.random.default_rng(5)
    noisy = with_exemplars(4, 320, [e + rng.normal(0, 0.004, e.shape) for e in whole.exemplars])
    assert find_parts([noisy, part], 8) == {2: (4,)}
    assert find_parts([noisy, whole, part], 8) == {2: (1, 4)}
    assert find_parts([noisy, whole, part], 8, containment=0.6) == {2: (1,)}
    # wholes may be limited to some concepts (the long-term memory): the others hold no part
    assert find_parts([noisy, whole, part], 8, wholes={4}) == {2: (4,)}
    assert find_parts([noisy, whole, part], 8, wholes=set()) == {}
    assert find_parts([noisy, whole, part], 8, parts={1, 4}) == {}  # nor these parts


def test_finding_parts_refuses_bad_settings(memory):
    from smcl.errors import ConfigError
    from smcl.subsumption import find_parts

    for kw in ({"containment": 0}, {"containment": float("nan")}, {"containment": True},
               {"length_ratio": 1.5}, {"length_ratio": 0}):
        with pytest.raises(ConfigError, match=next(iter(kw))):
            find_parts(memory, 8, **kw)
    with pytest.raises(ConfigError, match="n_sensors"):
        find_parts(memory, 0)


def test_the_fit_profile_is_the_brute_force_sliding_distance():
    import naive

    from smcl.subsumption import _fit_profile

    rng = np.random.default_rng(3)
    for n, length, width in ((50, 7, 8), (7, 7, 3), (30, 1, 1)):
        series, x = rng.random((n, width)), rng.random((length, width))
        np.testing.assert_allclose(_fit_profile(x, series),
                                   naive.naive_sliding_distance(series, x), atol=1e-10)
    const = np.ones((20, 2))
    np.testing.assert_allclose(_fit_profile(const[:5], const), 0.0, atol=1e-12)
    assert _fit_profile(np.zeros((9, 2)), np.zeros((5, 2))).size == 0
