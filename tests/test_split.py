"""Concept splitting (`smcl.split`): a concept whose exemplars differ on a sensor it lacks."""

import numpy as np
import pytest
from conftest import flashing_stream

from smcl import ConceptLearner, LearnerConfig, Split
from smcl.concept import Concept
from smcl.errors import ConfigError, InputError
from smcl.persistence import load_concepts, save_concepts
from smcl.split import plan_split, split

L, M, D = 40, 5, 10  # instance length, exemplar margin, dimensions


def _instance(turn: bool, rng) -> np.ndarray:
    """A wall-following instance on sensor 2 and the wheels; a turn lights sensors 0 and 7."""
    x = np.zeros((L + 2 * M, D))
    t = np.arange(L + 2 * M)
    x[:, 2] = 0.5 + 0.1 * np.sin(t / 5) + 0.01 * rng.standard_normal(len(t))
    x[:, 8], x[:, 9] = 0.4, 0.5
    if turn:
        bump = np.exp(-0.5 * ((t - M - 20) / 4.0) ** 2)
        x[:, 0], x[:, 7] = 0.45 * bump, 0.2 * bump
    return x


def _concept(turns, *, places=True) -> Concept:
    rng = np.random.default_rng(0)
    c = Concept(id=7, center=np.column_stack([np.full(L, 0.5), np.full(L, 0.4), np.full(L, 0.5)]),
                dims=(2, 8, 9), mu=0.01, sigma=1e-4, n=len(turns) + 3, found_length=L)
    for k, turn in enumerate(turns):
        s = 1000 * (k + 1)
        c.occurrences.append((s, s + L))
        c.add_exemplar(_instance(turn, rng), 16, start=s - M, span=(s, s + L))
        c.add_context(np.zeros((L + 20, 3)), (10, 10 + L), 16)
    c.occurrences.insert(0, (10, 10 + L))  # an older instance, no longer an exemplar
    return c


def test_exemplars_that_light_a_foreign_sensor_leave_with_a_new_concept():
    c = _concept([True, False, True, False, False])
    plan = plan_split(c, 8, active=0.1, still=0.02, min_group=2)
    assert plan is not None and plan.sensor == 0 and plan.dims == (0, 7)
    assert plan.leaving == (0, 2)
    n, occ = c.n, list(c.occurrences)
    child = split(c, plan, new_id=9, born=5000)

    assert child.id == 9 and child.born == 5000 and child.n == 2
    assert child.parent == 7 and c.parent is None and child.splits == c.splits == 1
    assert child.dims == c.dims == (0, 2, 7, 8, 9)
    assert child.occurrences == [occ[1], occ[3]]
    assert c.occurrences == [occ[0], occ[2], occ[4], occ[5]]
    assert c.n == n - 2 and len(c.exemplars) == 3 and len(child.exemplars) == 2
    assert c.contexts == [] and c.context_spans == []
    # the new concept's center carries the turn on sensor 0; the old one stays dark there
    assert child.center[:, 0].max() == pytest.approx(0.45, abs=0.01)
    assert np.abs(c.center[:, 0]).max() == 0.0
    # the old concept keeps its own center on its old dimensions
    assert np.array_equal(c.center[:, [1, 3, 4]],
                          np.column_stack([np.full(L, 0.5), np.full(L, 0.4), np.full(L, 0.5)]))
    # the new one's mu is its instances' mean distance to its center (their mean), as
    # accommodation keeps it; with mu="pairs" their pairwise distance, as a discovery's
    a, b = (e[M:M + L][:, list(child.dims)] for e in child.exemplars)
    assert np.allclose(child.center, (a + b) / 2)
    to_center = [float(np.mean(np.sum((x - child.center) ** 2, axis=1))) for x in (a, b)]
    assert child.mu == pytest.approx(np.mean(to_center))
    assert child.sigma == pytest.approx(np.var(to_center))
    c2 = _concept([True, False, True, False, False])
    paired = split(c2, plan_split(c2, 8, active=0.1, still=0.02, min_group=2), new_id=9,
                   born=5000, mu="pairs")
    pair = float(np.mean(np.sum((a - b) ** 2, axis=1)))
    assert paired.mu == pytest.approx(pair) and paired.sigma == 0.0
    # two instances sit four times as far from each other (squared) as each from their mean
    assert child.mu == pytest.approx(pair / 4)
    # the rest of the split is the same either way
    assert np.array_equal(paired.center, child.center) and paired.dims == child.dims
    assert c2.mu == c.mu and np.array_equal(c2.center, c.center)
    with pytest.raises(InputError, match="mu must be one of"):
        split(_concept([True, False, True, False, False]), plan, new_id=9, born=0, mu="mean")


def test_no_split_without_two_on_each_side_or_without_places():
    assert plan_split(_concept([True, False, False, False, False]), 8, active=0.1, still=0.02,
                      min_group=2) is None
    assert plan_split(_concept([False] * 6), 8, active=0.1, still=0.02, min_group=2) is None
    c = _concept([True, False, True, False])
    c.exemplar_starts, c.exemplar_spans = [], []
    assert plan_split(c, 8, active=0.1, still=0.02, min_group=2) is None
    # a sensor the concept holds decides nothing
    c = _concept([True, False, True, False])
    c.dims, c.center = (0, 2, 7, 8, 9), np.zeros((L, 5))
    assert plan_split(c, 8, active=0.1, still=0.02, min_group=2) is None


def test_an_exemplar_without_its_place_forgets_the_places_of_all():
    c = _concept([True, False])
    c.add_exemplar(np.zeros((L, D)), 16)
    assert c.exemplar_spans == [] and c.exemplar_starts == [] and len(c.exemplars) == 3
    with pytest.raises(InputError, match="start and span"):
        c.add_exemplar(np.zeros((L, D)), 16, start=0)


def test_a_grown_concept_splits_on_rows_its_exemplars_do_not_reach():
    c = _concept([True, False, True, False])
    # as growth leaves it: 8 more samples each side than the exemplars' margins hold
    c.center = np.vstack([np.full((8, 3), 0.3), c.center, np.full((8, 3), 0.3)])
    c.occurrences = [(s - 8, t + 8) for s, t in c.occurrences]
    c.exemplar_spans = [(s - 8, t + 8) for s, t in c.exemplar_spans]
    plan = plan_split(c, 8, active=0.1, still=0.02, min_group=2)
    child = split(c, plan, new_id=9, born=0)
    assert child.length == c.length == L + 16
    assert np.isfinite(child.center).all() and np.isfinite(c.center).all()
    assert np.isfinite(child.mu) and child.mu > 0


def test_split_concepts_survive_a_save_and_load(tmp_path):
    c = _concept([True, False, True, False])
    child = split(c, plan_split(c, 8, active=0.1, still=0.02, min_group=2), new_id=9, born=0)
    save_concepts(tmp_path / "m.npz", [c, child], config=LearnerConfig())
    back, _ = load_concepts(tmp_path / "m.npz")
    for was, now in zip([c, child], back, strict=True):
        assert now.exemplar_spans == was.exemplar_spans
        assert now.exemplar_starts == was.exemplar_starts
        assert now.dims == was.dims and now.parent == was.parent and now.splits == was.splits


@pytest.mark.parametrize("field, value", [("split", 1), ("split_min", 0),
                                          ("split_active", -1.0), ("split_still", 0.5),
                                          ("split_depth", 0), ("split_mu", "mean")])
def test_bad_split_settings_are_refused(field, value):
    with pytest.raises(ConfigError, match=field):
        LearnerConfig(**{field: value})


def test_the_learner_splits_a_concept_and_each_half_keeps_its_own_instances():
    # one pattern; from the 9th encounter on every other one also flashes sensor 0 (conftest)
    X = flashing_stream()
    flashes = lambda a, b: np.ptp(X[a:b, 0]) > 0.1  # noqa: E731

    plain = ConceptLearner(LearnerConfig(l_min=40))
    plain.process(X)
    assert plain.stats["splits"] == 0
    mixed = [c for c in plain.long_term if 0 not in c.dims
             and len({flashes(a, b) for a, b in c.occurrences}) == 2]
    assert mixed, "without splitting, one concept holds both kinds of encounter"

    learner = ConceptLearner(LearnerConfig(l_min=40, split=True))
    events = learner.process(X)
    splits = [e for e in events if isinstance(e, Split)]
    assert splits and learner.stats["splits"] == len(splits)
    assert all(e.sensor == 0 and e.dims == (0,) for e in splits)
    concepts = {c.id: c for c in (*learner.long_term, *learner.short_term)}
    for e in splits:
        old, new = concepts[e.concept_id], concepts[e.new_id]
        assert 0 in old.dims and 0 in new.dims
        # from the split on, each half takes only its own kind of encounter
        assert not any(flashes(a, b) for a, b in old.occurrences if a > e.t)
        assert all(flashes(a, b) for a, b in new.occurrences)
        assert new.n == len(new.occurrences) >= 2
    for c in concepts.values():
        assert len(c.exemplar_spans) == len(c.exemplars) == len(c.exemplar_starts)
        for ex, start, (s, t1) in zip(c.exemplars, c.exemplar_starts, c.exemplar_spans,
                                      strict=True):
            assert start <= s < t1 and np.array_equal(ex[s - start:min(len(ex), t1 - start)],
                                                      X[s:min(start + len(ex), t1)])



@pytest.mark.parametrize("rule", ["center", "pairs"])
def test_the_learner_gives_its_splits_the_configured_mu_rule(rule, monkeypatch):
    import smcl.learner

    seen = []

    def spy(concept, plan, **kw):
        seen.append(kw["mu"])
        return split(concept, plan, **kw)

    monkeypatch.setattr(smcl.learner, "split", spy)
    learner = ConceptLearner(LearnerConfig(l_min=40, split=True, split_min=2, split_mu=rule))
    learner.load_long_term([_concept([True, False, True, False, False])])
    learner._split(learner.long_term[0], 0, 0, "long")
    assert seen == [rule] and learner.stats["splits"] == 1 and len(learner.long_term) == 2
