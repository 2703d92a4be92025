from collections import Counter

import numpy as np
import pytest

from smcl import ConceptLearner, LearnerConfig
from smcl.concept import Concept
from smcl.datasets.motifs import planted_motifs
from smcl.errors import ConfigError, InputError
from smcl.events import (
    ChangePointEvent,
    Consolidation,
    Discovery,
    Eviction,
    Growth,
    Match,
    Promotion,
)

L_MIN = 40


def _config(**kw):
    return LearnerConfig(n_sensors=8, n_motors=2, l_min=L_MIN, **kw)


@pytest.fixture(scope="module")
def learned():
    stream = planted_motifs(l_min=L_MIN, n_occurrences=10, seed=0)
    learner = ConceptLearner(_config())
    events = learner.process(stream.X)
    return stream, learner, events


def _types(stream, concept: Concept) -> list[frozenset]:
    return [frozenset(stream.types_overlapping(a, b)) for a, b in concept.occurrences]


def _majority(stream, concept):
    counts = Counter(t for types in _types(stream, concept) for t in types)
    return counts.most_common(1)[0][0] if counts else None


def test_one_pure_long_term_concept_per_sensorimotor_type(learned):
    stream, learner, _ = learned
    sm_types = sorted(t for t, k in stream.kinds.items() if k == "sensorimotor")
    assert len(sm_types) == 3
    majority = [_majority(stream, c) for c in learner.long_term]
    assert sorted(majority) == sm_types  # exactly one per type, none else
    for concept, label in zip(learner.long_term, majority, strict=True):
        types = _types(stream, concept)
        pure = sum(t == frozenset({label}) for t in types)
        assert pure >= 0.9 * len(types), (concept.id, label, types)
        assert concept.n > learner.config.n_min and concept.kind == "sensorimotor"
        # a concept covers sensors and motors, among them some of its pattern's dimensions
        assert set(concept.dims) & set(stream.dims[label])
        assert any(d < 8 for d in concept.dims) and any(d >= 8 for d in concept.dims)
        assert concept.center.shape == (concept.length, len(concept.dims))
        assert learner.config.l_min <= concept.length <= learner.config.l_max


def test_no_concept_from_perceptual_or_motor_patterns(learned):
    stream, learner, _ = learned
    for concept in learner.long_term + learner.short_term:
        label = _majority(stream, concept)
        assert label is not None and stream.kinds[label] == "sensorimotor", (concept.id, label)
    assert learner.stats["perceptual_dropped"] > 0 and learner.stats["motor_dropped"] > 0


def test_events_tell_the_story_and_decisions_lag_by_l_max(learned):
    stream, learner, events = learned
    kinds = Counter(type(e).__name__ for e in events)
    assert kinds["Promotion"] == len(learner.long_term)
    assert kinds["Discovery"] >= len(learner.long_term)
    lag = learner.detector.lag
    for e in events:
        if isinstance(e, ChangePointEvent):
            assert e.t <= e.decided <= e.t + lag
        else:
            assert e.decided >= e.t + learner.config.l_max - 1
    ids = {c.id: c for c in learner.long_term + learner.short_term}
    for i, e in enumerate(events):
        if isinstance(e, Match) and not e.repeat and e.concept_id in ids:
            # a concept that grew later moved the ends of the instances it held then
            later = [g for g in events[i + 1:] if isinstance(g, Growth)
                     and g.concept_id == e.concept_id]
            left, right = sum(g.left for g in later), sum(g.right for g in later)
            assert (max(0, e.start - left), e.stop + right) in ids[e.concept_id].occurrences
            assert 0 <= e.p_value <= 1 and e.memory in ("long", "short")
    assert learner.t == len(stream.X)
    assert all(len(w.data) == 2 * learner.config.l_max for w in learner.working_memory)


def _snapshot(learner):
    return (
        learner.t,
        [(c.id, c.n, c.mu, c.center.tobytes()) for c in learner.long_term],
        [(c.id, c.n, c.mu, c.center.tobytes()) for c in learner.short_term],
        [(w.t, w.start) for w in learner.working_memory],
        dict(learner.stats),
    )


@pytest.fixture(scope="module")
def short_stream():
    return planted_motifs(l_min=L_MIN, n_occurrences=3, seed=4).X[:5000]


def test_bad_input_raises_leaves_memories_untouched_and_processing_continues(short_stream):
    X = short_stream
    clean = ConceptLearner(_config())
    expected = clean.process(X)
    dirty = ConceptLearner(_config())
    got = []
    bad_inputs = [np.full(10, np.nan), np.ones(9), np.ones(11), "abc", [[1.0] * 10] * 2,
                  np.r_[np.ones(9), np.inf]]
    for k, x in enumerate(X):
        if k % 700 == 350:
            before = _snapshot(dirty)
            with pytest.raises(InputError):
                dirty.update(bad_inputs[(k // 700) % len(bad_inputs)])
            assert _snapshot(dirty) == before
        got.extend(dirty.update(x))
    assert got == expected  # update row by row == process, bad samples ignored
    assert _snapshot(dirty) == _snapshot(clean)
    assert any(isinstance(e, Discovery) for e in expected)
    bad = X.copy()
    bad[100, 3] = np.nan
    before = _snapshot(dirty)
    with pytest.raises(InputError):
        dirty.process(bad)
    assert _snapshot(dirty) == before


def test_disabled_learner_matches_but_neither_discovers_nor_promotes(learned):
    stream, trained, _ = learned
    learner = ConceptLearner(_config())
    half = len(stream.X) // 2
    learner.process(stream.X[:half])
    learner.enabled = False
    w_before = [(w.t, w.start) for w in learner.working_memory]
    ids_before = {c.id for c in learner.long_term + learner.short_term}
    events = learner.process(stream.X[half:])
    assert not any(isinstance(e, (Discovery, Promotion)) for e in events)
    assert [(w.t, w.start) for w in learner.working_memory] == w_before
    assert {c.id for c in learner.long_term + learner.short_term} == ids_before
    assert any(isinstance(e, Match) for e in events)


def test_paper_defaults_run_at_the_paper_sizes():
    stream = planted_motifs(l_min=120, n_occurrences=2, n_types=1, gap=(1.0, 2.0),
                            n_samples=4000, seed=3)
    learner = ConceptLearner(LearnerConfig(n_sensors=8, n_motors=2))
    assert (learner.config.l_max, learner.config.w_hat, learner.config.window_length) == (
        1200, 24, 2400
    )
    learner.process(stream.X)
    assert learner.t == 4000
    assert learner.stats["cmd_calls"] >= 1 and len(learner.working_memory) >= 1
    for w in learner.working_memory:
        assert w.data.shape == (2400, 10) and w.start == w.t - 1200


@pytest.mark.parametrize(
    "kw",
    [
        {"l_min": 2},  # l_min <= w_hat
        {"l_min": 40, "l_max": 30},
        {"working_memory_size": 0},
        {"short_term_size": 0},
        {"long_term_size": 0},
        {"n_min": 0},
        {"match_level": 1.5},
        {"match_ties": "first"},
        {"flat_tol": 1.5},
        {"extension": "both"},
        {"trivial": "silent"},
        {"locality": "near"},
        {"memory_order": "short_first"},
        {"explained": "overlap"},
        {"complete_motor": 1},
        {"combine": "or"},
        {"max_seeds": 0},
        {"cmd_metric": "cosine"},
        {"count_repeats": 1},
        {"zeta": 0.0},
        {"l_min": 10**6},  # windows of 2 * 10**7 samples
    ],
)
def test_bad_configs_fail_at_construction(kw):
    with pytest.raises(ConfigError):
        ConceptLearner(LearnerConfig(n_sensors=8, n_motors=2, **kw))


def test_explained_by_dimensions_lets_a_motif_with_dimensions_the_concept_lacks_through():
    wall = Concept(id=0, center=np.zeros((240, 2)), dims=(2, 9), mu=0.01, sigma=0.0, n=5,
                   occurrences=[(100, 340)])
    by_stretch = ConceptLearner(_config())
    by_dims = ConceptLearner(_config(explained="dimensions"))
    for learner in (by_stretch, by_dims):
        learner.load_long_term([wall])
        # the same dimensions over the same stretch: explained either way
        assert learner._explained((120, 330), (2, 9))
        assert learner._explained((120, 330), (9,))
        # elsewhere in the stream: never
        assert not learner._explained((400, 640), (2, 9))
    # a motif that adds the front sensors and the left wheel over the concept's stretch
    assert by_stretch._explained((120, 330), (0, 2, 7, 8, 9))
    assert not by_dims._explained((120, 330), (0, 2, 7, 8, 9))


def test_explained_by_dimensions_still_learns_one_pure_concept_per_type():
    stream = planted_motifs(l_min=L_MIN, n_occurrences=10, seed=0)
    learner = ConceptLearner(_config(explained="dimensions"))
    learner.process(stream.X)
    sm_types = sorted(t for t, k in stream.kinds.items() if k == "sensorimotor")
    majority = [_majority(stream, c) for c in learner.long_term]
    assert sorted(set(majority)) == sm_types
    for concept, label in zip(learner.long_term, majority, strict=True):
        types = _types(stream, concept)
        assert sum(t == frozenset({label}) for t in types) >= 0.9 * len(types), (concept.id, types)


def test_explained_none_keeps_every_motif_cmd_finds():
    stream = planted_motifs(l_min=L_MIN, n_occurrences=10, seed=0)
    stats = {}
    for rule in ("stretch", "none"):
        learner = ConceptLearner(_config(explained=rule))
        learner.process(stream.X)
        stats[rule] = learner.stats
    # the paper's reading drops nothing as explained, and so discovers the same stretches again
    assert stats["none"]["claimed_dropped"] == 0 < stats["stretch"]["claimed_dropped"]
    assert stats["none"]["discoveries"] > stats["stretch"]["discoveries"]


def test_long_term_memory_can_start_from_saved_concepts(learned):
    stream, trained, _ = learned
    import copy

    saved = [copy.deepcopy(c) for c in trained.long_term]
    learner = ConceptLearner(_config())
    learner.load_long_term(saved)
    assert [c.id for c in learner.long_term] == [c.id for c in saved]
    learner.enabled = False
    n_before = {c.id: c.n for c in learner.long_term}
    events = learner.process(stream.X[: len(stream.X) // 2])
    matched = {e.concept_id for e in events if isinstance(e, Match) and e.memory == "long"}
    assert matched == set(n_before)  # every saved concept recognises its pattern again
    assert all(c.n >= n_before[c.id] for c in learner.long_term)
    bad = Concept(id=99, center=np.zeros((50, 2)), dims=(3, 10), mu=0.1, sigma=0.0, n=4)
    with pytest.raises(InputError):
        learner.load_long_term([bad])
    with pytest.raises(InputError):
        learner.load_long_term([copy.deepcopy(saved[0])])  # id in use
    nan = copy.deepcopy(saved[0])
    nan.id, nan.center[3, 0] = 100, np.nan
    with pytest.raises(InputError, match="finite"):
        learner.load_long_term([nan])
    assert len(learner.long_term) == len(saved)


def test_a_detector_of_another_width_is_refused():
    from smcl.change_point import ChangeDetector

    with pytest.raises(ConfigError):
        ConceptLearner(_config(), detector=ChangeDetector(_config(), n_dims=7))


def test_consolidation_moves_the_short_term_concepts_with_enough_instances():
    # four planted occurrences: two concepts end the stream in SM with 3 instances, one in LM
    X = planted_motifs(l_min=L_MIN, n_occurrences=4, seed=1).X
    learner = ConceptLearner(_config())
    learner.process(X)
    short = [(c.id, c.n) for c in learner.short_term]
    long_ids = [c.id for c in learner.long_term]
    assert short and long_ids and {n for _, n in short} == {3}
    before = _snapshot(learner)
    assert learner.consolidate(4) == []  # none has 4
    assert _snapshot(learner) == before
    for bad in (0, -1, True, 2.5, "2", None):
        with pytest.raises(InputError, match="min_instances"):
            learner.consolidate(bad)
        assert _snapshot(learner) == before
    for bad in (-1, True, 2.5, None):
        with pytest.raises(InputError, match="min_length"):
            learner.consolidate(3, bad)
        assert _snapshot(learner) == before
    lengths = {c.id: c.length for c in learner.short_term}
    assert learner.consolidate(3, max(lengths.values()) + 1) == []  # none is that long
    assert _snapshot(learner) == before
    events = learner.consolidate(3)
    assert [(e.concept_id, e.n) for e in events] == short
    assert all(isinstance(e, Consolidation) and e.t == e.decided == learner.t - 1
               for e in events)
    assert learner.short_term == []
    assert [c.id for c in learner.long_term] == long_ids + [i for i, _ in short]
    assert learner.stats["consolidated"] == len(short)
    assert learner.stats["promotions"] == before[-1]["promotions"]  # not a promotion
    # the concepts go on learning in LM: the same stream again matches them there
    events = learner.process(X)
    moved = {i for i, _ in short}
    assert any(isinstance(e, Match) and e.concept_id in moved and e.memory == "long"
               for e in events)


def test_consolidation_into_a_full_long_term_memory_evicts_as_promotion_does():
    X = planted_motifs(l_min=L_MIN, n_occurrences=4, seed=1).X
    learner = ConceptLearner(_config(long_term_size=1))
    learner.process(X)
    (held,) = learner.long_term
    short = [c.id for c in learner.short_term]
    events = learner.consolidate(2)
    evicted = [e.item for e in events if isinstance(e, Eviction)]
    assert [e.concept_id for e in events if isinstance(e, Consolidation)] == short
    assert len(learner.long_term) == 1 and len(evicted) == len(short)
    assert held.id in evicted


def test_consolidation_can_leave_the_short_concepts_in_short_term_memory():
    X = planted_motifs(l_min=L_MIN, n_occurrences=4, seed=1).X
    learner = ConceptLearner(_config())
    learner.process(X)
    lengths = sorted(c.length for c in learner.short_term)
    assert len(set(lengths)) > 1, "the short-term concepts are of one length: nothing to tell"
    cut = lengths[-1]
    kept = [c.id for c in learner.short_term if c.length < cut]
    moved = [c.id for c in learner.short_term if c.length >= cut]
    events = learner.consolidate(2, cut)
    assert [e.concept_id for e in events] == moved
    assert [c.id for c in learner.short_term] == kept


def test_consolidation_leaves_the_excluded_concepts_in_short_term_memory():
    X = planted_motifs(l_min=L_MIN, n_occurrences=4, seed=1).X
    learner = ConceptLearner(_config())
    learner.process(X)
    short = [c.id for c in learner.short_term]
    assert len(short) > 1, "one short-term concept: nothing to tell apart"
    stay = {short[0], 10_000}  # an id no concept has changes nothing
    events = learner.consolidate(2, exclude=stay)
    assert [e.concept_id for e in events] == short[1:]
    assert [c.id for c in learner.short_term] == [short[0]]
    assert learner.stats["consolidated"] == len(short) - 1
