from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from smcl import Arbiter, Behavior, ConfigError, InputError
from smcl.concept_behavior import (
    ConceptBehavior,
    ConceptBehaviorConfig,
    activation_of,
    recognise,
)

N_S, N_M = 3, 2
#: the replay that runs forward from a start (the default is "track")
START = ConceptBehaviorConfig(trigger="start_match", horizon=40)


def bump_concept(cid=1, length=40, height=0.8):
    """Silent start, then a bump on sensor 0 while motors turn; dims = sensor 0, both motors."""
    t = np.arange(length)
    s0 = np.where(t >= 5, height * np.sin(np.pi * (t - 5) / (length - 5)), 0.0)
    left = np.where(t >= 5, 0.3, 1.0)
    right = np.ones(length)
    return SimpleNamespace(id=cid, center=np.stack([s0, left, right], axis=1), dims=(0, 3, 4))


def feed(behavior, sensor0):
    acts, cmds = [], []
    for v in sensor0:
        behavior.step(np.array([v, 0.0, 0.0]), 0.0)
        acts.append(behavior.activation)
        cmds.append(behavior.command.copy())
    return np.array(acts), np.array(cmds)


def test_activation_formula_and_range():
    assert activation_of(0.0) == 0.5
    d = np.linspace(0, 20, 11)
    a = np.array([activation_of(x) for x in d])
    np.testing.assert_allclose(a, 1 - np.exp(d) / (1 + np.exp(d)), rtol=1e-6, atol=1e-12)
    assert np.all(np.diff(a) < 0) and np.all(a > 0) and activation_of(1e6) >= 0


def test_silent_start_concept_idles_in_free_space_and_fires_at_onset():
    c = bump_concept()
    b = ConceptBehavior(c, N_S, N_M, START)
    acts, _ = feed(b, np.zeros(100))
    assert np.all(acts == 0) and b.replays_started == 0
    # the same bump the concept holds: replay starts at the onset and predicts perfectly
    acts, cmds = feed(b, c.center[:, 0])
    assert b.replays_started == 1
    onset = int(np.flatnonzero(c.center[:, 0] > 0.02)[0])
    running = acts > 0
    assert running.sum() == len(c.center) - onset
    np.testing.assert_allclose(acts[running], 0.5)
    # it replays the concept's motor channels, in the motors' own order
    np.testing.assert_allclose(cmds[running], c.center[onset:, 1:])


def test_activation_ranks_the_concept_that_predicts_better():
    good, bad = bump_concept(1, height=0.8), bump_concept(2, height=0.3)
    bg, bb = ConceptBehavior(good, N_S, N_M, START), ConceptBehavior(bad, N_S, N_M, START)
    signal = np.concatenate([np.zeros(10), good.center[:, 0]])
    rng = np.random.default_rng(0)
    signal = np.clip(signal + np.where(signal > 0, rng.normal(0, 0.02, signal.size), 0), 0, 1)
    ag, _ = feed(bg, signal)
    ab, _ = feed(bb, signal)
    both = (ag > 0) & (ab > 0)
    assert both.sum() > 20
    assert np.all(ag[both][5:] > ab[both][5:])


def test_recognise_breaks_exact_ties_by_the_prior():
    # two concepts holding the same signal (as steady wall following is held by several): the
    # paper's rule takes the first, the prior the one met more often
    rare, common = bump_concept(1), bump_concept(2)
    rare.n, common.n = 3, 12
    signal = np.concatenate([np.zeros(10), rare.center[:, 0]])
    for prior, expected in ((0.0, 1), (1e-5, 2)):
        config = ConceptBehaviorConfig(trigger="start_match", horizon=40, prior=prior)
        bs = [ConceptBehavior(c, N_S, N_M, config) for c in (rare, common)]
        winners = []
        for v in signal:
            for b in bs:
                b.step(np.array([v, 0.0, 0.0]), 0.0)
            w = recognise(bs, floor=0.1)
            winners.append(None if w is None else w.concept.id)
        assert winners[:10] == [None] * 10  # idle in free space: nothing recognised
        assert {w for w in winners[10:] if w is not None} == {expected}


def test_recognise_weighs_the_prior_against_the_distance():
    """The concept met 100 times beats a nearer one exactly while d2 - d1 < prior * ln 100.

    Without a lookback (the prior alone, the reading before ties were looked back on).
    """
    def stub(cid, d, n, prior):
        return SimpleNamespace(activation=activation_of(d), concept=SimpleNamespace(id=cid, n=n),
                               config=ConceptBehaviorConfig(prior=prior, lookback=()))

    edge = 1e-5 * np.log(100)  # 4.6e-5
    for gap, expected in ((0.9 * edge, 2), (1.1 * edge, 1)):
        near, common = stub(1, 0.01, 1, 1e-5), stub(2, 0.01 + gap, 100, 1e-5)
        assert recognise([near, common], floor=0.1).concept.id == expected
        # the paper's rule: the nearer one, whatever the counts
        near, common = stub(1, 0.01, 1, 0.0), stub(2, 0.01 + gap, 100, 0.0)
        assert recognise([near, common], floor=0.1).concept.id == 1
    # below the floor nothing counts; a concept without a count weighs as one instance
    assert recognise([stub(1, 3.0, 5, 1e-5)], floor=0.1) is None
    nameless = SimpleNamespace(activation=0.5, concept=SimpleNamespace(id=3),
                               config=ConceptBehaviorConfig(lookback=()))
    assert recognise([nameless, stub(4, 0.0, 1, 1e-5)], floor=0.1) is nameless
    with pytest.raises(ConfigError, match="share one prior"):
        recognise([stub(1, 0.0, 1, 0.0), stub(2, 0.0, 1, 1e-5)], floor=0.1)
    with pytest.raises(ConfigError, match="prior"):
        ConceptBehaviorConfig(prior=-1e-5)


def test_recognise_looks_back_on_near_ties_only():
    """Within `tie` over the last second the 2 s distance decides, then 4 s, then the prior.

    With ``lookback=(2, 4)`` (the default before session 20) and ``tie_break="count"`` (the
    default before session 9): the prior alone after the lookback.
    """
    def stub(cid, d, n, over=None, tie=1e-3, share_margin=50, lookback=(2, 4)):
        over = over or {}
        config = ConceptBehaviorConfig(tie=tie, tie_break="count", share_margin=share_margin,
                                       lookback=lookback)
        return SimpleNamespace(activation=activation_of(d), concept=SimpleNamespace(id=cid, n=n),
                               config=config, distance_over=lambda m: over.get(m))

    # tied at 1 s (the common one a little nearer, so the prior alone would take it); the rare
    # one is nearer over 2 s
    rare, common = stub(1, 0.0005, 2, {2: 0.01, 4: 0.5}), stub(2, 0.0, 50, {2: 0.02, 4: 0.1})
    assert recognise([common, rare], floor=0.1) is rare
    # tied at 1 s and 2 s: 4 s decides
    a, b = stub(1, 0.0, 50, {2: 0.01, 4: 0.3}), stub(2, 0.0, 2, {2: 0.0105, 4: 0.2})
    assert recognise([a, b], floor=0.1) is b
    # tied all the way back: the prior (most instances)
    a, b = stub(1, 0.0, 2, {2: 0.01, 4: 0.2}), stub(2, 0.0, 50, {2: 0.01, 4: 0.2})
    assert recognise([a, b], floor=0.1) is b
    # not tied at 1 s: the nearer one, whatever the past and the counts
    near, far = stub(1, 0.01, 2, {2: 0.9, 4: 0.9}), stub(2, 0.02, 50, {2: 0.0, 4: 0.0})
    assert recognise([far, near], floor=0.1) is near
    # a length one tied behavior cannot give is skipped: 4 s decides
    a, b = stub(1, 0.0, 50, {4: 0.3}), stub(2, 0.0, 2, {2: 0.0, 4: 0.2})
    assert recognise([a, b], floor=0.1) is b
    # the default lookback, 2 s alone: tied at 1 s and 2 s, the prior decides whatever 4 s says
    assert ConceptBehaviorConfig().lookback == (2,)
    a, b = (stub(1, 0.0, 50, {2: 0.01, 4: 0.3}, lookback=(2,)),
            stub(2, 0.0, 2, {2: 0.0105, 4: 0.2}, lookback=(2,)))
    assert recognise([a, b], floor=0.1) is a
    with pytest.raises(ConfigError, match="share one prior"):
        recognise([stub(1, 0.0, 1), stub(2, 0.0, 1, tie=1e-9)], floor=0.1)
    with pytest.raises(ConfigError, match="share_margin"):  # shares over other stretches
        recognise([stub(1, 0.0, 1), stub(2, 0.0, 1, share_margin=0)], floor=0.1)
    for bad in ((1,), (2, "4"), 2, (True,)):
        with pytest.raises(ConfigError, match="lookback"):
            ConceptBehaviorConfig(lookback=bad)
    assert ConceptBehaviorConfig(lookback=[np.int64(2), 4]).lookback == (2, 4)
    with pytest.raises(ConfigError, match="tie"):
        ConceptBehaviorConfig(tie=-1.0)


def test_start_match_for_a_concept_that_starts_active_and_abort():
    t = np.arange(30)
    center = np.stack([0.5 + 0.01 * t, np.full(30, 0.5), np.full(30, -0.5)], axis=1)
    c = SimpleNamespace(id=7, center=center, dims=(1, 3, 4))
    cfg = ConceptBehaviorConfig(trigger="start_match", start_length=5, start_tolerance=0.01,
                                abort_distance=0.05)
    b = ConceptBehavior(c, N_S, N_M, cfg)
    for v in center[:, 0]:
        b.step(np.array([0.0, v, 0.0]), 0.0)
    assert b.replays_started == 1
    assert b.replay_step is None  # ran to the end and went idle
    # a signal that starts right and then departs is abandoned
    b.reset()
    wrong = np.concatenate([center[:5, 0], np.ones(20)])
    for v in wrong:
        b.step(np.array([0.0, v, 0.0]), 0.0)
    assert b.replays_started >= 1 and b.replay_step is None and b.activation == 0


def test_loop_trigger_never_idles():
    c = bump_concept(length=20)
    b = ConceptBehavior(c, N_S, N_M, ConceptBehaviorConfig(trigger="loop"))
    acts, _ = feed(b, np.zeros(65))
    assert np.all(acts > 0) and b.replays_started == 4


def test_competes_in_the_arbiter_against_a_fixed_behavior():
    class Wander(Behavior):
        def step(self, sensors, t):
            self.command = np.ones(2)

    c = bump_concept()
    arb = Arbiter([Wander("wander", 2, activation=0.1), ConceptBehavior(c, N_S, N_M)])
    winners = [arb.step(np.array([v, 0, 0.0]), 0.0).winner
               for v in np.concatenate([np.zeros(10), c.center[:, 0]])]
    assert winners[:15] == ["wander"] * 15
    assert set(winners[16:49]) == {"concept-1"}


def test_bad_input_and_bad_concepts():
    b = ConceptBehavior(bump_concept(), N_S, N_M)
    with pytest.raises(InputError, match="non-finite"):
        b.step(np.array([np.nan, 0, 0]), 0.0)
    with pytest.raises(InputError, match="3 values"):
        b.step(np.zeros(4), 0.0)
    with pytest.raises(ConfigError, match="center must have shape"):
        ConceptBehavior(SimpleNamespace(id=1, center=np.zeros((5, 2)), dims=(0, 1, 2)), N_S, N_M)
    with pytest.raises(ConfigError, match="outside"):
        ConceptBehavior(SimpleNamespace(id=1, center=np.zeros((5, 1)), dims=(9,)), N_S, N_M)
    with pytest.raises(ConfigError, match="trigger"):
        ConceptBehaviorConfig(trigger="sometimes")


def test_horizon_forgets_an_early_mismatch_the_paper_reading_keeps():
    c = bump_concept(length=200)
    signal = c.center[:, 0].copy()
    onset = int(np.flatnonzero(c.center[:, 0] > 0.02)[0])
    signal[onset + 3 : 30] += 0.5  # a bad start, then a perfect prediction
    paper = ConceptBehavior(c, N_S, N_M, ConceptBehaviorConfig(trigger="start_match", horizon=None))
    ours = ConceptBehavior(c, N_S, N_M, ConceptBehaviorConfig(trigger="start_match", horizon=20))
    ap, _ = feed(paper, signal)
    ao, _ = feed(ours, signal)
    assert ap[150] < ao[150]
    assert ao[150] == pytest.approx(0.5, abs=1e-3)  # 120 steps after the mismatch: forgotten
    # the paper's d: distance summed since the start over the steps executed since
    d = np.sum((signal[onset:151] - c.center[onset:151, 0]) ** 2) / (151 - onset)
    assert ap[150] == pytest.approx(activation_of(d))


def test_sensorimotor_comparison_counts_the_executed_command():
    c = bump_concept()
    sensors = ConceptBehavior(c, N_S, N_M, replace(START, compare="sensors"))
    both = ConceptBehavior(c, N_S, N_M, replace(START, compare="sensorimotor"))
    for b in (sensors, both):
        for v in c.center[:, 0]:
            b.step(np.array([v, 0.0, 0.0]), 0.0)
            b.executed(np.array([-1.0, -1.0]))  # far from the concept's (0.3, 1.0)
    assert sensors.replays_started == both.replays_started == 1
    assert sensors.mean_distance is None and both.mean_distance is None  # both ran to the end
    s2 = ConceptBehavior(c, N_S, N_M, replace(START, compare="sensors"))
    b2 = ConceptBehavior(c, N_S, N_M, replace(START, compare="sensorimotor"))
    for b in (s2, b2):
        for v in c.center[:20, 0]:
            b.step(np.array([v, 0.0, 0.0]), 0.0)
            b.executed(np.array([-1.0, -1.0]))
    assert s2.activation == pytest.approx(0.5) and b2.activation < 0.3


def test_track_trigger_finds_the_phase_wherever_the_signal_enters_the_concept():
    t = np.arange(200)
    chirp = 0.5 + 0.3 * np.sin(t**2 / 900.0)  # no two stretches alike: one true phase
    center = np.stack([chirp, 0.2 + t / 400, 1 - t / 400], axis=1)
    c = SimpleNamespace(id=3, center=center, dims=(0, 3, 4))
    b = ConceptBehavior(c, N_S, N_M, ConceptBehaviorConfig(trigger="track", track_length=20))
    feed(b, np.zeros(5))
    assert b.activation == 0 and b.replay_step is None  # silence idles it
    acts, cmds = feed(b, center[70:130, 0])  # the robot enters the pattern at its sample 70
    assert b.replays_started == 1
    np.testing.assert_allclose(acts[25:], 0.5)  # perfectly predicted once 20 samples are seen
    # it commands the motors of the sample after the tracked stretch
    np.testing.assert_allclose(cmds[-1], center[130, 1:])
    with pytest.raises(ConfigError, match="track_length"):
        ConceptBehaviorConfig(trigger="track", track_length=1)


def test_recognise_by_share_among_the_still_tied_then_by_count():
    def stub(cid, d, n, share, over=None):
        over = over or {2: 0.0, 4: 0.0}
        return SimpleNamespace(activation=activation_of(d), concept=SimpleNamespace(id=cid, n=n),
                               config=ConceptBehaviorConfig(tie_break="share"),
                               distance_over=lambda m: over.get(m),
                               share_within=lambda level: share)

    # tied all the way back: the larger share wins over the larger count
    typical, frequent = stub(1, 0.0, 2, 0.9), stub(2, 0.0, 50, 0.4)
    assert recognise([frequent, typical], floor=0.1) is typical
    # equal shares: the count decides, as with tie_break="count"
    a, b = stub(1, 0.0, 2, 0.5), stub(2, 0.0, 50, 0.5)
    assert recognise([a, b], floor=0.1) is b
    # share only decides among the tied: a nearer one wins whatever the shares
    near, far = stub(1, 0.01, 2, 0.1), stub(2, 0.02, 2, 1.0)
    assert recognise([far, near], floor=0.1) is near
    # the lookback still comes first: the one nearer over 2 s wins though its share is smaller
    past, share = stub(1, 0.0, 2, 0.1, {2: 0.0, 4: 0.0}), stub(2, 0.0, 2, 1.0, {2: 0.5})
    assert recognise([share, past], floor=0.1) is past
    with pytest.raises(ConfigError, match="tie_break"):
        recognise([stub(1, 0.0, 1, 0.5), SimpleNamespace(
            activation=0.5, concept=SimpleNamespace(id=3, n=1),
            config=ConceptBehaviorConfig(tie_break="count"))], floor=0.1)
