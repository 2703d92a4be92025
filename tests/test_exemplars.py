"""Exemplars: a concept's instances kept as the robot lived them, and recognising with them."""

from types import SimpleNamespace

import numpy as np
import pytest

from smcl import ConceptLearner, ConfigError, InputError, LearnerConfig
from smcl.concept import Concept
from smcl.concept_behavior import ConceptBehavior, ConceptBehaviorConfig, _ExemplarBank, recognise
from smcl.datasets.motifs import planted_motifs
from smcl.persistence import VERSION, load_concepts, save_concepts

N_S, N_M = 3, 2


def concept(cid=0, length=30):
    rng = np.random.default_rng(cid)
    return Concept(id=cid, center=rng.random((length, 2)), dims=(0, 3), mu=0.1, sigma=0.01, n=2)


def test_add_exemplar_keeps_the_newest_and_copies():
    c = concept()
    segs = [np.full((5 + i, 5), float(i)) for i in range(6)]
    for s in segs:
        c.add_exemplar(s, limit=4)
    assert [e[0, 0] for e in c.exemplars] == [2.0, 3.0, 4.0, 5.0]
    segs[5][:] = -1.0  # the concept holds its own copy
    assert c.exemplars[-1][0, 0] == 5.0
    c.add_exemplar(np.ones((3, 5)), limit=0)  # 0 keeps none: nothing changes
    assert len(c.exemplars) == 4


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((0, 5)), np.full((3, 5), np.nan)])
def test_a_bad_exemplar_is_refused_and_loses_nothing(bad):
    c = concept()
    c.add_exemplar(np.ones((4, 5)), limit=3)
    with pytest.raises(InputError, match="exemplar"):
        c.add_exemplar(bad, limit=3)
    assert len(c.exemplars) == 1 and np.all(c.exemplars[0] == 1.0)


@pytest.fixture(scope="module")
def learned():
    stream = planted_motifs(l_min=40, n_occurrences=8, seed=1)
    learner = ConceptLearner(LearnerConfig(n_sensors=8, n_motors=2, l_min=40, exemplars=5,
                                           exemplar_margin=10))
    learner.process(stream.X)
    return stream, learner


def test_the_learner_keeps_each_instance_with_its_context(learned):
    stream, learner = learned
    concepts = [*learner.long_term, *learner.short_term]
    assert learner.long_term, "the planted stream should give long-term concepts"
    for c in concepts:
        assert len(c.exemplars) == min(c.n, 5)
        # the newest instances, in order: each is the stream around its occurrence, all dims
        for (start, stop), e in zip(c.occurrences[-len(c.exemplars):], c.exemplars, strict=True):
            assert e.shape[1] == stream.X.shape[1]
            assert stop - start <= e.shape[0] <= stop - start + 20
            hits = [a for a in range(max(0, start - 10), start + 1)
                    if a + e.shape[0] >= stop and np.array_equal(stream.X[a:a + e.shape[0]], e)]
            assert hits, f"concept {c.id}: exemplar is not the stream around {start, stop}"


def test_exemplars_zero_keeps_the_papers_concept():
    stream = planted_motifs(l_min=40, n_occurrences=4, n_types=1, seed=2)
    learner = ConceptLearner(LearnerConfig(n_sensors=8, n_motors=2, l_min=40, exemplars=0))
    learner.process(stream.X)
    concepts = [*learner.long_term, *learner.short_term]
    assert concepts and all(c.exemplars == [] for c in concepts)


@pytest.mark.parametrize("kw", [{"exemplars": -1}, {"exemplar_margin": 2.5}])
def test_bad_exemplar_settings_fail_at_construction(kw):
    with pytest.raises(ConfigError, match="exemplar"):
        LearnerConfig(**kw)


def test_the_bank_finds_the_stretch_a_brute_force_search_finds():
    rng = np.random.default_rng(5)
    exemplars = [rng.random((40 + 7 * i, N_S + N_M)) for i in range(3)]
    k = 6
    bank = _ExemplarBank.of(exemplars, N_S, N_M, k)
    bank.REFRESH = 25  # the incremental distances and the periodic exact ones both checked
    readings = rng.random((120, N_S))
    readings[40:60] = exemplars[1][10:30, :N_S]  # an exact stretch: found with distance 0
    for t, x in enumerate(readings):
        bank.push(x)
        found = bank.nearest()
        if t < k - 1:
            assert found is None
            continue
        recent = readings[t - k + 1:t + 1]
        best = (np.inf, None)
        for j, e in enumerate(exemplars):
            for o in range(e.shape[0] - k):  # stretches followed by a sample to replay
                d = np.sum((recent - e[o:o + k, :N_S]) ** 2) / k
                best = min(best, (d, (j, o)), key=lambda b: b[0])
        row, d = found
        j, o = best[1]
        assert d == pytest.approx(best[0], rel=1e-9, abs=1e-12)
        assert bank.position[row] == o + k
        np.testing.assert_array_equal(bank.command[row], exemplars[j][o + k, N_S:])
        if t == 59:
            assert (j, o) == (1, 24) and d < 1e-12


def test_a_repeated_reading_reuses_its_distances_to_the_bit():
    rng = np.random.default_rng(11)
    exemplars = [rng.random((50 + 9 * i, N_S + N_M)) for i in range(3)]
    exemplars[0][5:25, :N_S] = 0.0  # silence in an exemplar, as the robot's have
    k = 6
    reusing = _ExemplarBank.of(exemplars, N_S, N_M, k, lookback=2)
    fresh = _ExemplarBank.of(exemplars, N_S, N_M, k, lookback=2)
    readings = rng.random((160, N_S))
    readings[20:50] = 0.0  # silence
    readings[70:90] = readings[69]  # one reading held
    readings[120:125] = 0.0  # silence again, then a reset inside it
    reused = 0
    for t, x in enumerate(readings):
        if t == 122:
            reusing.reset()
            fresh.reset()
        before = reusing._p[-1] if reusing._p else None
        reusing.push(x.copy())
        reused += reusing._p[-1] is before
        fresh._last_key = None  # never reuse: every step computes its distances
        fresh.push(x)
        assert reusing.nearest() == fresh.nearest()
        assert reusing.nearest_over(2) == fresh.nearest_over(2)
        if reusing._d is not None:
            np.testing.assert_array_equal(reusing._d, fresh._d)
    assert reused == 29 + 20 + 3  # the repeats (21-49, 70-89, 121, 123-124), none across the reset


def test_a_behavior_recognises_an_instance_its_mean_does_not_resemble():
    t = np.arange(120)
    # two instances of one concept met at different distances: their mean is neither
    near = np.stack([0.8 * np.abs(np.sin(t / 9.0)), 0.1 * np.ones(120), np.zeros(120),
                     0.2 + t / 300, 1 - t / 300], axis=1)
    far = near.copy()
    far[:, 0] *= 0.3
    c = Concept(id=4, center=0.5 * (near + far)[:, [0, 3, 4]], dims=(0, 3, 4), mu=0.1,
                sigma=0.01, n=2, exemplars=[near, far])
    ex = ConceptBehavior(c, N_S, N_M)  # default: exemplars
    mean = ConceptBehavior(c, N_S, N_M, ConceptBehaviorConfig(model="center"))
    for v in far[30:80, :N_S]:
        ex.step(v, 0.0)
        mean.step(v, 0.0)
    assert ex.activation == pytest.approx(0.5)  # the far instance predicts itself exactly
    assert mean.activation < ex.activation - 0.005
    np.testing.assert_array_equal(ex.command, far[80, N_S:])  # and drives as it drove then
    for _ in range(25):  # silence idles it
        ex.step(np.zeros(N_S), 0.0)
    assert ex.activation == 0.0 and ex.replay_step is None


def test_without_exemplars_the_behavior_uses_the_center():
    center = np.random.default_rng(1).random((60, 3))
    plain = SimpleNamespace(id=1, center=center, dims=(0, 3, 4))
    a = ConceptBehavior(plain, N_S, N_M)
    b = ConceptBehavior(plain, N_S, N_M, ConceptBehaviorConfig(model="center"))
    for v in center[10:40, 0]:
        a.step(np.array([v, 0.0, 0.0]), 0.0)
        b.step(np.array([v, 0.0, 0.0]), 0.0)
        assert a.activation == b.activation
    with pytest.raises(ConfigError, match="model"):
        ConceptBehaviorConfig(model="prototype")


def test_exemplars_survive_a_save_and_load(tmp_path, learned):
    _, learner = learned
    path = save_concepts(tmp_path / "lm.npz", learner.long_term, config=learner.config)
    back, header = load_concepts(path)
    assert header["version"] == VERSION
    for a, b in zip(learner.long_term, back, strict=True):
        assert len(a.exemplars) == len(b.exemplars) > 0
        assert a.exemplar_spans == b.exemplar_spans and a.exemplar_starts == b.exemplar_starts
        for x, y in zip(a.exemplars, b.exemplars, strict=True):
            np.testing.assert_array_equal(x, y)
    plain = [concept(7)]  # a concept without exemplars round-trips to none
    back, _ = load_concepts(save_concepts(tmp_path / "plain.npz", plain))
    assert back[0].exemplars == []


def test_a_behavior_picks_up_an_exemplar_its_concept_gains():
    t = np.arange(150)
    old = np.stack([0.5 + 0.3 * np.sin(t / 7.0), 0.9 * np.ones(150), np.zeros(150),
                    np.ones(150), np.ones(150)], axis=1)
    new = np.stack([0.6 + 0.3 * np.cos(t**2 / 500.0), 0.2 * np.ones(150), np.zeros(150),
                    -np.ones(150), np.ones(150)], axis=1)
    c = Concept(id=5, center=old[:, [0, 3, 4]], dims=(0, 3, 4), mu=0.1, sigma=0.01, n=2,
                exemplars=[old])
    b = ConceptBehavior(c, N_S, N_M)
    for v in new[20:40, :N_S]:
        b.step(v, 0.0)
    before = b.activation
    c.add_exemplar(new, limit=4)  # e.g. a disabled learner accommodated the concept
    for v in new[40:45, :N_S]:
        b.step(v, 0.0)
    assert before < 0.45 and b.activation == pytest.approx(0.5)
    np.testing.assert_array_equal(b.command, new[45, N_S:])
    # the rebuilt bank saw the readings the old one had, as far back as the lookback reaches
    for v in new[45:120, :N_S]:
        b.step(v, 0.0)
    c.add_exemplar(old, limit=4)
    b.step(new[120, :N_S], 0.0)
    reach = max(b.config.lookback)
    assert b.distance_over(reach) == pytest.approx(0.0, abs=1e-12)


def test_keeping_exemplars_changes_no_decision_of_the_learner(learned):
    stream, with_exemplars = learned
    plain = ConceptLearner(LearnerConfig(n_sensors=8, n_motors=2, l_min=40, exemplars=0))
    events = plain.process(stream.X)
    again = ConceptLearner(with_exemplars.config)
    assert again.process(stream.X) == events  # every event, field for field
    for a, b in zip([*plain.long_term, *plain.short_term],
                    [*again.long_term, *again.short_term], strict=True):
        assert (a.id, a.dims, a.n, a.occurrences, a.mu, a.sigma) == \
            (b.id, b.dims, b.n, b.occurrences, b.mu, b.sigma)
        np.testing.assert_array_equal(a.center, b.center)


def test_exemplar_level_keeps_only_confident_matches():
    from smcl.events import Match

    stream = planted_motifs(l_min=40, n_occurrences=6, n_types=2, seed=3)
    level = 0.999
    learner = ConceptLearner(LearnerConfig(n_sensors=8, n_motors=2, l_min=40,
                                           exemplar_level=level))
    events = learner.process(stream.X)
    concepts = [*learner.long_term, *learner.short_term]
    kept = {c.id: 2 for c in concepts}  # a discovery keeps its two instances
    skipped = 0
    for e in events:
        if isinstance(e, Match) and not e.repeat and e.concept_id in kept:
            kept[e.concept_id] += e.p_value >= level
            skipped += e.p_value < level
    assert skipped > 0, "the stream should hold matches below the level"
    assert {c.id: len(c.exemplars) for c in concepts} == {k: min(v, 16) for k, v in kept.items()}
    with pytest.raises(ConfigError, match="exemplar_level"):
        LearnerConfig(exemplar_level=1.5)


def test_the_bank_looks_back_as_a_brute_force_search_does():
    rng = np.random.default_rng(7)
    exemplars = [rng.random((30 + 11 * i, N_S + N_M)) for i in range(3)]
    k, lookback = 5, 3
    bank = _ExemplarBank.of(exemplars, N_S, N_M, k, lookback=lookback)
    bank.REFRESH = 17
    readings = rng.random((130, N_S))
    readings[50:70] = exemplars[2][20:40, :N_S]  # 4 k samples of one exemplar, exactly
    since = 0  # readings since the last reset
    for t, x in enumerate(readings):
        if t == 100:  # a reset forgets the past: nothing to look back on until it refills
            bank.reset()
            since = 0
        bank.push(x)
        since += 1
        # the lengths asked in any order, some steps none (the sums of one step are reused)
        for m in rng.permutation(lookback)[:rng.integers(0, lookback + 1)] + 1:
            got = bank.nearest_over(int(m))
            if since < m * k:
                assert got is None
                continue
            recent = readings[t - m * k + 1:t + 1]
            best = min((np.sum((recent - e[o:o + m * k, :N_S]) ** 2) / (m * k)
                        for e in exemplars for o in range(e.shape[0] - m * k)), default=np.inf)
            assert got == pytest.approx(best, rel=1e-9, abs=1e-12)
        if t == 69:
            assert bank.nearest_over(3) < 1e-12 and bank.nearest_over(2) < 1e-12
    with pytest.raises(ValueError, match="m must be"):
        bank.nearest_over(4)
    # a stretch longer than every exemplar: none
    short = _ExemplarBank.of([rng.random((12, N_S + N_M))], N_S, N_M, k, lookback=3)
    for x in readings[:20]:
        short.push(x)
    assert short.nearest_over(2) is not None and short.nearest_over(3) is None


def test_ties_over_the_last_second_are_broken_by_looking_further_back():
    # both concepts hold the same steady stretch (as wall and corner concepts hold steady wall
    # following); only `ramp` holds what came before it. The prior alone takes the common one.
    t = np.arange(80)
    steady = np.tile([0.6, 0.2, 0.0, 0.5, 0.5], (40, 1))
    before_a = np.stack([0.6 * t[:40] / 40, 0.1 * np.ones(40), np.zeros(40),
                         np.ones(40), np.zeros(40)], axis=1)
    before_b = before_a.copy()
    before_b[:, 1] = 0.4  # a different approach
    ramp = Concept(id=1, center=np.zeros((80, 2)), dims=(0, 3), mu=0.1, sigma=0.01, n=3,
                   exemplars=[np.vstack([before_a, steady])])
    common = Concept(id=2, center=np.zeros((80, 2)), dims=(0, 3), mu=0.1, sigma=0.01, n=30,
                     exemplars=[np.vstack([before_b, steady])])
    readings = np.vstack([before_a, steady[:30]])[:, :N_S]
    for lookback, expected in (((2, 4), 1), ((), 2)):
        config = ConceptBehaviorConfig(lookback=lookback)
        bs = [ConceptBehavior(c, N_S, N_M, config) for c in (ramp, common)]
        for x in readings:
            for b in bs:
                b.step(x, 0.0)
        assert bs[0].activation == bs[1].activation == 0.5  # tied over the last second
        if lookback:
            assert bs[0].distance_over(2) < 1e-12 < bs[1].distance_over(2)
        assert recognise(bs, floor=0.1).concept.id == expected


def test_the_share_tie_break_gives_a_state_to_the_concept_that_lives_in_it():
    """Two concepts hold steady following exactly; one only passes through it (a corner).

    Over the last 1 and 2 s both are at distance 0, so the lookback cannot part them. The
    count gives the state to the concept met more often (the corner one here); the share to
    the one whose exemplars are mostly that state.
    """
    steady = np.tile([0.3, 0.0, 0.0, 1.0, 1.0], (200, 1))
    turn = steady.copy()
    turn[90:130, 1] = np.sin(np.linspace(0, np.pi, 40))  # the front sensor sees a second wall
    turn[90:130, 3] = -1.0
    wall = Concept(id=1, center=steady[:120, [0, 3]], dims=(0, 3), mu=0.1, sigma=0.01, n=4)
    corner = Concept(id=2, center=turn[:120, [0, 3]], dims=(0, 3), mu=0.1, sigma=0.01, n=20)
    for c, e in ((wall, steady), (corner, turn)):
        c.add_exemplar(e, limit=4)
    winners = {}
    for tie_break in ("count", "share"):
        config = ConceptBehaviorConfig(tie_break=tie_break, share_margin=0)
        bs = [ConceptBehavior(c, N_S, N_M, config) for c in (wall, corner)]
        for _ in range(100):
            for b in bs:
                b.step(np.array([0.3, 0.0, 0.0]), 0.0)
        assert [b.activation for b in bs] == [0.5, 0.5]
        assert [b.distance_over(m) for b in bs for m in config.lookback] == [0.0] * 2 * len(
            config.lookback)
        share = [b.share_within(1e-3) for b in bs]
        assert share[0] == 1.0 and 0.5 < share[1] < 1.0
        winners[tie_break] = recognise(bs, floor=0.1).concept.id
    assert winners == {"count": 2, "share": 1}
    with pytest.raises(ConfigError, match="tie_break"):
        ConceptBehaviorConfig(tie_break="vote")


def test_a_share_margin_takes_the_share_over_the_instance_not_its_context():
    """The context kept around an instance weighs in the share unless `share_margin` leaves
    it out.

    Both concepts hold steady following to the last bit. Here the wall concept's instance is
    all following and its context silence; the corner concept's instance turns in its middle
    and its context is following. Over every stretch the corner one holds the larger share of
    following; over their instances the wall one does.
    """
    steady = np.array([0.3, 0.0, 0.0, 1.0, 1.0])
    silence = np.array([0.0, 0.0, 0.0, 1.0, 1.0])
    wall_ex = np.vstack([np.tile(silence, (50, 1)), np.tile(steady, (150, 1)),
                         np.tile(silence, (50, 1))])
    corner_ex = np.tile(steady, (260, 1))
    corner_ex[110:150, 1] = 0.8  # the front sensor sees the next wall
    wall = Concept(id=1, center=np.zeros((150, 2)), dims=(0, 3), mu=0.1, sigma=0.01, n=5)
    corner = Concept(id=2, center=np.zeros((160, 2)), dims=(0, 3), mu=0.1, sigma=0.01, n=5)
    wall.add_exemplar(wall_ex, limit=4)
    corner.add_exemplar(corner_ex, limit=4)
    shares, winners = {}, {}
    for margin in (0, 50):
        config = ConceptBehaviorConfig(share_margin=margin)
        bs = [ConceptBehavior(c, N_S, N_M, config) for c in (wall, corner)]
        for _ in range(100):
            for b in bs:
                b.step(steady[:N_S], 0.0)
        assert [b.activation for b in bs] == [0.5, 0.5]
        shares[margin] = [b.share_within(1e-3) for b in bs]
        winners[margin] = recognise(bs, floor=0.1).concept.id
    # k = 20: the wall's stretches starting at 50..180 are all following, of 230 (all 131 of
    # those inside the margin); the corner's avoid its turn at 0..90 and 150..239 of 240
    assert shares[0] == pytest.approx([131 / 230, 181 / 240])
    assert shares[50] == pytest.approx([1.0, 82 / 141])
    assert winners == {0: 2, 50: 1}
    for bad in (-1, 2.5, True):
        with pytest.raises(ConfigError, match="share_margin"):
            ConceptBehaviorConfig(share_margin=bad)


def test_the_share_inside_a_margin_is_the_brute_force_count():
    rng = np.random.default_rng(7)
    k, margin, level = 20, 15, 0.05
    exemplars = [rng.random((n, N_S + N_M)) * 0.3 for n in (90, 40, 140)]
    bank = _ExemplarBank.of(exemplars, N_S, N_M, k, share_margin=margin)
    readings = rng.random((60, N_S)) * 0.3
    for x in readings:
        bank.push(x)
    last = readings[-k:]
    hits = total = 0
    for e in exemplars:
        for o in range(margin, e.shape[0] - k - margin + 1):
            if o + k >= e.shape[0]:  # no sample after it to replay: never chosen
                continue
            total += 1
            hits += np.mean(np.sum((e[o:o + k, :N_S] - last) ** 2, axis=1)) <= level
    assert total > 0 and bank.share(level) == pytest.approx(hits / total)
    plain = _ExemplarBank.of(exemplars, N_S, N_M, k)
    for x in readings:
        plain.push(x)
    assert plain.share(level) != bank.share(level)


def test_with_velocity_the_bank_compares_readings_and_their_change_as_brute_force_does():
    rng = np.random.default_rng(11)
    exemplars = [rng.random((35 + 9 * i, N_S + N_M)) for i in range(3)]
    k, w = 6, 3.0
    bank = _ExemplarBank.of(exemplars, N_S, N_M, k, lookback=2, velocity=w)
    bank.REFRESH = 19

    def features(a, first_change=None):
        change = np.zeros_like(a)
        change[1:] = np.diff(a, axis=0)
        if first_change is not None:
            change[0] = first_change
        return np.concatenate([a, w * change], axis=1)

    readings = rng.random((90, N_S))
    readings[30:50] = exemplars[2][10:30, :N_S]
    for t, x in enumerate(readings):
        bank.push(x)
        if t < 2 * k:
            continue
        for m in (1, 2):
            recent = features(readings[:t + 1])[-m * k:]  # the first reading's change is 0
            best = min(np.sum((recent - features(e[:, :N_S])[o:o + m * k]) ** 2) / (m * k)
                        for e in exemplars for o in range(e.shape[0] - m * k))
            got = bank.nearest()[1] if m == 1 else bank.nearest_over(2)
            assert got == pytest.approx(best, rel=1e-9, abs=1e-12)
        if t == 49:  # inside the copied stretch, its changes are the exemplar's too
            assert bank.nearest_over(2) < 1e-12
    # the change matters: a constant offset costs nothing in it, a jump does
    flat = _ExemplarBank.of([np.zeros((40, N_S + N_M))], N_S, N_M, k, velocity=w)
    plain = _ExemplarBank.of([np.zeros((40, N_S + N_M))], N_S, N_M, k)
    for bank_ in (flat, plain):
        for x in [np.full(N_S, 0.1)] * k + [np.full(N_S, 0.5)]:
            bank_.push(x)
    assert flat.nearest()[1] > plain.nearest()[1]
    with pytest.raises(ConfigError, match="velocity"):
        ConceptBehaviorConfig(velocity=-1.0)


# ---------------------------------------------------------------- a part defers to its whole
def _tracking_pair(whole_noise):
    """A part and a whole holding the same readings; the whole's exemplar off by `whole_noise`."""
    t = np.arange(120)
    lived = np.stack([0.5 + 0.3 * np.sin(t / 9), 0.2 + 0.1 * np.cos(t / 5), 0.1 * np.ones(120),
                      np.ones(120), 0.5 * np.ones(120)], axis=1)
    whole_ex = lived.copy()
    whole_ex[:, :N_S] += whole_noise
    part = Concept(id=1, center=np.zeros((40, 2)), dims=(0, 3), mu=0.1, sigma=0.01, n=3,
                   exemplars=[lived[30:90]])
    whole = Concept(id=2, center=np.zeros((100, 2)), dims=(0, 3), mu=0.1, sigma=0.01, n=3,
                    exemplars=[whole_ex])
    return lived[30:90, :N_S], part, whole


def _run(behaviors, readings):
    """Arbiter steps over `behaviors`: (activations, winner, own activations) per reading."""
    from smcl import Arbiter

    arbiter = Arbiter(behaviors)
    rows = []
    for x in readings:
        arb = arbiter.step(x, 0.0)
        rows.append((dict(arb.activations), arb.winner,
                     {b.name: b.raw_activation for b in behaviors}))
    return rows


def test_a_whole_takes_its_parts_evidence_and_is_credited_with_it():
    readings, part_c, whole_c = _tracking_pair(whole_noise=0.01)
    # these exemplars are instances without context: the share counts all of their stretches
    plain = ConceptBehaviorConfig(share_margin=0)
    part, whole = (ConceptBehavior(c, N_S, N_M, plain) for c in (part_c, whole_c))
    # on its own the part predicts its own exemplar exactly: it out-activates the whole
    alone = _run([part, whole], readings)
    assert all(a["concept-1"] > a["concept-2"] > 0.1 for a, _, _ in alone[25:55])
    assert all(w == "concept-1" for _, w, _ in alone[25:55])
    # as a part of the whole (listed first, so it steps before it: the arbiter settles after
    # every behavior has stepped), the whole is as active as its part
    part.defer_to(whole)
    for b in (part, whole):
        b.reset()
    together = _run([part, whole], readings)
    for (acts, _, raw), (_, _, raw_alone) in zip(together[25:55], alone[25:55], strict=True):
        assert acts["concept-2"] == acts["concept-1"] == raw["concept-1"] == 0.5
        assert raw["concept-2"] == raw_alone["concept-2"] < 0.5  # its own, kept
    # ... proposes the part's command, and recognition credits it, by every rule
    for b in (part, whole):
        b.reset()
    _run([part, whole], readings[:45])
    assert whole.lifted_by is part
    np.testing.assert_array_equal(whole.command, part.command)
    for cfg in (ConceptBehaviorConfig(), ConceptBehaviorConfig(lookback=(), prior=0.0),
                ConceptBehaviorConfig(lookback=())):
        for b in (part, whole):
            b.config = cfg
        assert recognise([part, whole], floor=0.1) is whole
    # looking back and counting typical stretches take in the part's exemplars
    assert whole.distance_over(2) == part.distance_over(2)
    assert whole.share_within(1e-3) == part.share_within(1e-3) > 0


def test_a_whole_that_fits_better_than_its_part_keeps_its_own_evidence():
    readings, part_c, whole_c = _tracking_pair(whole_noise=0.0)
    part_c.exemplars = [e + 0.05 for e in part_c.exemplars]  # now the part is the one off
    part, whole = (ConceptBehavior(c, N_S, N_M) for c in (part_c, whole_c))
    part.defer_to(whole)
    for acts, winner, raw in _run([part, whole], readings)[25:55]:
        assert acts["concept-2"] == raw["concept-2"] > acts["concept-1"]
        assert winner == "concept-2"
    assert whole.lifted_by is None


def test_along_a_chain_no_part_is_more_active_than_the_whole_above_it():
    readings, part_c, whole_c = _tracking_pair(whole_noise=0.01)
    _, _, top_c = _tracking_pair(whole_noise=0.02)
    top_c.id = 3
    part, whole, top = (ConceptBehavior(c, N_S, N_M) for c in (part_c, whole_c, top_c))
    part.defer_to(whole)
    whole.defer_to(top)
    for acts, _, raw in _run([top, part, whole], readings[:45])[25:]:
        assert acts["concept-1"] == acts["concept-2"] == acts["concept-3"] == raw["concept-1"]
        assert raw["concept-1"] > raw["concept-2"] > raw["concept-3"] > 0.1
    assert top.lifted_by is whole and whole.lifted_by is part
    # unlinking gives each its own evidence back
    part.defer_to()
    assert whole.parts == [] and part.wholes == []
    acts, _, raw = _run([top, part, whole], readings[:30])[-1]
    assert acts["concept-2"] == raw["concept-2"] < acts["concept-1"]


def test_deferring_in_a_circle_or_to_another_kind_of_behavior_is_refused():
    _, part_c, whole_c = _tracking_pair(0.0)
    a, b = (ConceptBehavior(c, N_S, N_M) for c in (part_c, whole_c))
    with pytest.raises(ConfigError, match="leads back"):
        a.defer_to(a)
    a.defer_to(b)
    with pytest.raises(ConfigError, match="leads back"):
        b.defer_to(a)
    assert b.wholes == [] and b.parts == [a]  # the refused link changed nothing
    with pytest.raises(ConfigError, match="concept behavior"):
        b.defer_to(SimpleNamespace(wholes=[]))
    a.defer_to()
    assert a.wholes == [] and b.parts == []


def test_a_part_of_two_wholes_lifts_both_and_recognition_decides_between_them():
    readings, part_c, whole_c = _tracking_pair(whole_noise=0.01)
    _, _, other_c = _tracking_pair(whole_noise=0.02)
    other_c.id, other_c.n = 3, 30
    part, whole, other = (ConceptBehavior(c, N_S, N_M) for c in (part_c, whole_c, other_c))
    part.defer_to(whole, other)
    assert whole.parts == other.parts == [part]
    for acts, _, _ in _run([part, whole, other], readings[:45])[25:]:
        assert acts["concept-1"] == acts["concept-2"] == acts["concept-3"] == 0.5
    # tied, with the same evidence: the count decides, and the part never recognises
    assert recognise([part, whole, other], floor=0.1) is other
