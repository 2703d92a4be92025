"""Concept growth (smcl.growth): a concept extends where its recent instances go on agreeing."""

from collections import Counter

import numpy as np
import pytest

from smcl import ConceptLearner, LearnerConfig
from smcl.concept import Concept
from smcl.datasets.motifs import planted_motifs
from smcl.events import Growth
from smcl.growth import grow
from smcl.persistence import VERSION, load_concepts, save_concepts

W_HAT = 8
PATTERN = 200      # the pattern the instances share
CUT = 90           # what the concept knows of it at first
MARGIN = 150


def _pattern(rng, length=PATTERN):
    u = np.linspace(0, 1, length)
    sensor = 0.5 + 0.4 * np.sin(2 * np.pi * 3 * u + rng.uniform(0, 0.1))
    motor = 0.3 * np.cos(2 * np.pi * 2 * u)
    return np.stack([sensor, motor], axis=1)


def _instance(rng, base, noise=0.01):
    """A context: 60 samples of silence, the pattern with noise, silence to MARGIN."""
    x = base + rng.normal(0, noise, base.shape)
    pre = np.zeros((60, 2))
    post = np.zeros((MARGIN, 2))
    return np.vstack([pre, x, post]), 60


def _concept(rng, n_instances=6, cut_short=0, follow=None):
    base = _pattern(rng)
    contexts, spans = [], []
    for i in range(n_instances):
        ctx, start = _instance(rng, base if follow is None else follow(i, base))
        if i < cut_short:  # this instance's encounter ended right after the concept's end
            ctx = ctx[: start + CUT + 2]
        contexts.append(ctx)
        spans.append((start, start + CUT))
    inst = np.array([c[s0:s1] for c, (s0, s1) in zip(contexts, spans, strict=True)])
    center = inst.mean(axis=0)
    per = ((inst - center) ** 2).sum(axis=2).mean(axis=1)
    concept = Concept(id=1, center=center, dims=(0, 8), mu=per.mean(), sigma=per.var(),
                      n=n_instances, occurrences=[(1000 * i, 1000 * i + CUT)
                                                  for i in range(n_instances)],
                      contexts=contexts, context_spans=spans)
    return concept, base


def _grow(concept, **kw):
    args = dict(w_hat=W_HAT, tolerance=4.0, agree=0.5, margin=MARGIN + 60, l_max=1000,
                min_instances=3)
    args.update(kw)
    return grow(concept, 8, **args)


def test_a_cut_short_concept_grows_to_the_pattern_its_instances_share():
    rng = np.random.default_rng(0)
    concept, base = _concept(rng)
    left, right = _grow(concept)
    # the pattern's end lies PATTERN - CUT samples past the concept's: growth stops there
    # (silence after it is trivial), within the frontier's length
    assert left == 0
    assert PATTERN - CUT - W_HAT <= right <= PATTERN - CUT + 1
    assert concept.length == CUT + right
    shared = min(right, PATTERN - CUT)
    np.testing.assert_allclose(concept.center[CUT:CUT + shared], base[CUT:CUT + shared], atol=0.05)
    assert concept.occurrences == [(1000 * i, 1000 * i + CUT + right) for i in range(6)]
    assert all(s1 - s0 == CUT + right for s0, s1 in concept.context_spans)
    # a second try finds nothing more
    assert _grow(concept) == (0, 0)


def test_the_statistics_take_the_extension_in():
    rng = np.random.default_rng(1)
    concept, _ = _concept(rng)
    mu0, sigma0, length0 = concept.mu, concept.sigma, concept.length
    contexts = [c.copy() for c in concept.contexts]
    spans = list(concept.context_spans)
    _, right = _grow(concept)
    # the supporting instances' mean point-wise distance to the consensus over the extension
    ext = np.array([c[s1:s1 + right] for c, (_, s1) in zip(contexts, spans, strict=True)])
    consensus = np.median(ext, axis=0)
    d = ((ext - consensus) ** 2).sum(axis=2).mean(axis=1)
    np.testing.assert_allclose(concept.center[length0:], consensus)
    assert concept.mu == pytest.approx((length0 * mu0 + right * d.mean()) / (length0 + right))
    assert concept.sigma == pytest.approx(
        (length0 ** 2 * sigma0 + right ** 2 * d.var()) / (length0 + right) ** 2)


def test_instances_that_go_separate_ways_do_not_grow_the_concept():
    rng = np.random.default_rng(2)

    def diverge(i, base):
        out = base.copy()
        out[CUT:] = _pattern(np.random.default_rng(100 + i))[CUT:] * rng.uniform(0.2, 1.5)
        out[CUT:, 0] = np.roll(out[CUT:, 0], 17 * i)
        return out

    concept, _ = _concept(rng, follow=diverge)
    before = concept.center.copy()
    assert _grow(concept) == (0, 0)
    np.testing.assert_array_equal(concept.center, before)


def test_a_minority_of_cut_short_instances_does_not_stop_growth_but_a_majority_does():
    rng = np.random.default_rng(3)
    few, _ = _concept(rng, n_instances=6, cut_short=2)
    assert _grow(few)[1] >= PATTERN - CUT - W_HAT
    many, _ = _concept(rng, n_instances=6, cut_short=4)
    assert _grow(many) == (0, 0)


def test_too_few_instances_or_l_max_stop_growth():
    rng = np.random.default_rng(4)
    concept, _ = _concept(rng, n_instances=2)
    assert _grow(concept) == (0, 0)
    concept, _ = _concept(rng)
    assert _grow(concept, l_max=CUT + 30) == (0, 30)
    assert concept.length == CUT + 30


def test_contexts_survive_a_save_and_load(tmp_path):
    rng = np.random.default_rng(5)
    concept, _ = _concept(rng)
    path = save_concepts(tmp_path / "lm.npz", [concept])
    (back,), header = load_concepts(path)
    assert header["version"] == VERSION
    assert back.context_spans == concept.context_spans
    for a, b in zip(back.contexts, concept.contexts, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_concept_refuses_a_context_that_cannot_hold_its_instance():
    rng = np.random.default_rng(6)
    concept, _ = _concept(rng)
    with pytest.raises(ValueError, match="cannot hold"):
        concept.add_context(np.zeros((50, 2)), (10, 60), 16)
    with pytest.raises(ValueError, match="dims"):
        concept.add_context(np.zeros((100, 3)), (10, 60), 16)


# ---------------------------------------------------------------------- in the learner
L_MIN = 40


@pytest.fixture(scope="module")
def planted():
    return planted_motifs(l_min=L_MIN, n_occurrences=10, seed=0)


def _learn(stream, grow_on):
    learner = ConceptLearner(LearnerConfig(n_sensors=8, n_motors=2, l_min=L_MIN, grow=grow_on))
    return learner, learner.process(stream.X)


def _coverage(stream, concept):
    """Median share of its planted occurrence that each instance covers."""
    out = []
    for a, b in concept.occurrences:
        best = max((min(b, o.stop) - max(a, o.start)) / (o.stop - o.start)
                   for o in stream.occurrences)
        out.append(best)
    return float(np.median(out))


def test_the_learner_grows_concepts_and_they_stay_pure(planted):
    base, _ = _learn(planted, False)
    learner, events = _learn(planted, True)
    grown = [e for e in events if isinstance(e, Growth)]
    assert grown and learner.stats["growths"] == len(grown)
    for e in grown:
        assert e.length == e.before + e.left + e.right and e.left + e.right > 0
    # still one pure long-term concept per sensorimotor type
    sm_types = sorted(t for t, k in planted.kinds.items() if k == "sensorimotor")
    labels = []
    for c in learner.long_term:
        types = [frozenset(planted.types_overlapping(a, b)) for a, b in c.occurrences]
        label = Counter(t for ts in types for t in ts).most_common(1)[0][0]
        labels.append(label)
        assert sum(ts == frozenset({label}) for ts in types) >= 0.9 * len(types)
        assert c.length <= learner.config.l_max
        assert len(c.contexts) == len(c.context_spans) <= learner.config.grow_instances
    assert sorted(labels) == sm_types
    # and they cover more of their patterns than without growth
    cover = np.mean([_coverage(planted, c) for c in learner.long_term])
    cover0 = np.mean([_coverage(planted, c) for c in base.long_term])
    assert cover > cover0


def test_a_disabled_learner_does_not_grow(planted):
    learner, _ = _learn(planted, True)
    lengths = {c.id: c.length for c in learner.long_term}
    learner.enabled = False
    events = learner.process(planted.X[:6000])
    assert not any(isinstance(e, Growth) for e in events)
    assert {c.id: c.length for c in learner.long_term} == lengths


def test_a_concept_grows_to_at_most_cap_times_its_found_length():
    rng = np.random.default_rng(7)
    concept, _ = _concept(rng)
    concept.found_length = CUT
    left, right = _grow(concept, cap=1.5)
    assert concept.length == CUT + left + right == int(1.5 * CUT)
    assert _grow(concept, cap=1.5) == (0, 0)
    # a discovered concept knows its found length
    found = Concept.from_pair(3, np.zeros((40, 2)), np.ones((40, 2)), (0, 8), kind="sensorimotor",
                              occurrences=[(0, 40), (100, 140)])
    assert found.found_length == 40


def test_growth_settings_are_checked():
    from smcl.errors import ConfigError

    for bad in ({"grow_cap": 0.5}, {"grow_min": 0}, {"grow_agree": 0}, {"grow_tolerance": -1},
                {"grow": "yes"}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            LearnerConfig(**bad)
    assert LearnerConfig(grow_cap=None).grow_cap is None
