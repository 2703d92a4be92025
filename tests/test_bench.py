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


# ---------------------------------------------------------------- the recognition anatomy
def _active(name, d1, *longer, n=3):
    from bench.bench_recognition_anatomy import Active

    return Active(name, (d1, *longer), n)


def test_each_wrong_step_gets_the_cause_that_decided_it():
    from bench.bench_recognition_anatomy import cause

    labels = {"a": "wall", "b": "corner", "c": "cube"}
    tie = 1e-3
    wall, corner = _active("a", 0.2, 0.3, 0.4), _active("b", 0.1, 0.2, 0.3)

    def why(truth, active, lookback=(2, 4), labels=labels):
        return cause(truth, "b", active, labels, tie, lookback)

    assert why("corner", [wall, corner]) == "right"
    assert why("cylinder", [wall, corner]) == "type not learned"
    assert why("cube", [wall, corner]) == "right type idle"
    assert why("wall", [wall, corner]) == "nearer over 1 s"
    # tied over 1 s, the lookback chose the wrong one over 2 s, or only over 4 s
    assert why("wall", [_active("a", 0.1, 0.3, 0.4), corner]) == "lost over 2 s"
    assert why("wall", [_active("a", 0.1, 0.2, 0.4), corner]) == "lost over 4 s"
    assert why("wall", [_active("a", 0.1, 0.2, 0.3), corner]) == "tied to the end"
    # a lookback length some behavior cannot give yet is skipped, as recognise skips it
    assert why("wall", [_active("a", 0.1, None, 0.4), corner]) == "lost over 4 s"
    # the best concept of the right type is the one compared
    assert why("wall", [_active("x", 0.5), _active("a", 0.1, 0.2, 0.3), corner],
               labels={**labels, "x": "wall"}) == "tied to the end"
    # the default lookback, 2 s alone: lost over 2 s, or tied to the end (4 s is never asked)
    assert cause("wall", "b", [_active("a", 0.1, 0.3), _active("b", 0.1, 0.2)], labels,
                 tie) == "lost over 2 s"
    assert cause("wall", "b", [_active("a", 0.1, 0.2), _active("b", 0.1, 0.2)], labels,
                 tie) == "tied to the end"


def test_the_causes_follow_the_lookback():
    from bench.bench_recognition_anatomy import CAUSES, causes

    assert causes((2, 4))[4:] == ("lost over 2 s", "lost over 4 s", "tied to the end")
    assert causes(())[3:] == ("nearer over 1 s", "tied to the end")
    assert CAUSES == causes()


def test_the_anatomy_counts_the_protocols_own_recognition():
    """On a short protocol, the anatomy's steps and right steps are RecognitionLog's."""
    from app import experiment
    from app.experiment import ExperimentConfig
    from bench.bench_recognition_anatomy import CAUSES, anatomy
    from smcl import LearnerConfig

    cfg = ExperimentConfig(sessions=2, learn_every=2, minutes=4, workers=1, seed=1,
                           learner=LearnerConfig(l_min=60))
    got = anatomy(cfg, offsets=(1,), workers=1)
    assert set(got["causes"]) <= set(CAUSES)
    assert got["steps"] == sum(got["causes"].values()) > 0
    assert got["mixed_right"] <= got["mixed"] and got["mixed_right"] <= got["mixed_could"]
    (learned,) = experiment._learn_chain(cfg, cfg.learning_sessions)
    labels = {f"concept-{s.id}": s.label for s in learned.scores}
    assert got["labels"][1] == labels
    categories = {f"concept-{s.id}": s.category for s in learned.scores}
    tally = experiment._evaluate((cfg, 2, learned.concepts, labels, categories, {}))["tally"]
    assert got["steps"] == tally.samples
    assert got["causes"]["right"] == tally.correct


def test_the_anatomy_links_parts_as_the_protocol_does():
    """With defer_parts, the anatomy's behaviors defer to wholes as `_evaluate`'s do."""
    from app import experiment
    from app.experiment import ExperimentConfig
    from bench.bench_recognition_anatomy import anatomy
    from smcl import LearnerConfig

    # so loose a containment that the short protocol's few concepts are linked at all
    cfg = ExperimentConfig(sessions=2, learn_every=2, minutes=4, workers=1, seed=1,
                           learner=LearnerConfig(l_min=60), defer_parts=True, containment=1e3,
                           defer_length=1.0)
    (learned,) = experiment._learn_chain(cfg, cfg.learning_sessions)
    assert learned.parts, "the test needs at least one part linked to a whole"
    got = anatomy(cfg, offsets=(1,), workers=1)
    labels = {f"concept-{s.id}": s.label for s in learned.scores}
    categories = {f"concept-{s.id}": s.category for s in learned.scores}
    linked = experiment._evaluate((cfg, 2, learned.concepts, labels, categories, learned.parts))
    unlinked = experiment._evaluate((cfg, 2, learned.concepts, labels, categories, {}))
    assert got["steps"] == linked["tally"].samples
    assert got["causes"]["right"] == linked["tally"].correct
    # the links changed what was recognised, so matching the linked run is not a coincidence
    assert (linked["tally"].samples, linked["tally"].correct) != (
        unlinked["tally"].samples, unlinked["tally"].correct)


# ---------------------------------------------------------------- the learning chain's replay
def test_a_replayed_chain_learns_what_the_protocol_learns():
    """The recorded learning sessions, replayed, give the protocol's lifelong memory to the id."""
    from dataclasses import replace

    from app.experiment import ExperimentConfig, _learn_chain
    from app.scoring import TYPES
    from bench.bench_learning_chain import record, replay
    from smcl import LearnerConfig

    cfg = ExperimentConfig(sessions=3, learn_every=2, minutes=3, workers=1, seed=2,
                           learner=LearnerConfig(l_min=60))
    data = record(cfg, cache=None)
    assert list(data["sessions"]) == [1, 3] and data["ends"][-1] == len(data["X"]) == 2 * 3600
    chain = replay(data, cfg.learner, cfg.corner_steps, cfg.consolidate,
                   cfg.consolidate_length)
    learned = list(_learn_chain(cfg, cfg.learning_sessions))
    for scores, outcome in zip(chain.scores, learned, strict=True):
        assert [(s.id, s.n, s.label, s.category) for s in scores] == [
            (s.id, s.n, s.label, s.category) for s in outcome.scores]
    assert chain.basic == [sum(s.category == "basic" for s in o.scores) for o in learned]
    assert chain.missing == [
        [t for t in TYPES if t not in {s.label for s in o.scores if s.category == "basic"}]
        for o in learned]
    assert all(len(m) == 4 - b for m, b in zip(chain.missing, chain.basic, strict=True))
    assert any(o.scores for o in learned)  # something was learned to compare
    # without consolidation the chain is another one, and the replay follows it too
    plain = replace(cfg, consolidate=0)
    chain = replay(data, plain.learner, plain.corner_steps, plain.consolidate,
                   plain.consolidate_length)
    learned = list(_learn_chain(plain, plain.learning_sessions))
    assert [[(s.id, s.n) for s in scores] for scores in chain.scores] == [
        [(s.id, s.n) for s in o.scores] for o in learned]


# ---------------------------------------------------------------- where corners' turns go
def test_each_turn_gets_the_fate_of_its_change_point():
    """Turns are sorted by the decision on the change point nearest them, as documented."""
    from bench.bench_corners import FATES, fates
    from smcl.events import ChangePointEvent, Discovery, FailedDiscovery, Match

    def cp(t, dims, window=True):
        return ChangePointEvent(t=t, decided=t + 5, dims=dims, score=0.9, window=window)

    def match(t, start, stop, repeat=False):
        return Match(t=t, decided=t + 1200, concept_id=5, memory="long", p_value=1.0,
                     offset=0, start=start, stop=stop, distance=0.1, repeat=repeat)

    events = [
        Discovery(t=40, decided=1240, concept_id=5, dims=(2, 9), length=120,
                  occurrences=((0, 120), (400, 520)), partner_t=20),
        cp(102, (0, 1, 8)), match(102, 0, 95),                   # beside the turn, blind
        cp(505, (0, 2, 8)), match(505, 480, 600, repeat=True),   # through it, sees ps2
        cp(690, (0, 1)),                                          # discovered: two motifs
        Discovery(t=690, decided=1890, concept_id=6, dims=(0, 1), length=120,
                  occurrences=((600, 720), (900, 1020)), partner_t=300),
        Discovery(t=690, decided=1890, concept_id=7, dims=(0,), length=120,
                  occurrences=((610, 730), (910, 1030)), partner_t=300),
        cp(899, (0, 7)), FailedDiscovery(t=899, decided=2099),
        cp(1101, (0,), window=False),                            # no window: never decided
        cp(1500, (3,)),                                           # too far from any turn
    ]
    spans = [(100, 126), (300, 326), (500, 526), (700, 726), (900, 926), (1100, 1126)]
    counts, marks = fates(events, spans, n_sensors=8)
    assert tuple(counts) == FATES
    assert dict(counts) == {"no change point": 1, "beside": 1, "through": 1, "discovered": 1,
                            "working memory": 2}
    assert dict(marks) == {"blind": 1, "repeat": 1}


def test_the_turns_of_a_recorded_session_are_its_corner_passages():
    """On a real recorded stream every corner passage's turn gets one fate."""
    import numpy as np

    from app.experiment import ExperimentConfig
    from app.scoring import interactions
    from bench.bench_corners import run, turns
    from bench.bench_learning_chain import record
    from smcl import LearnerConfig

    cfg = ExperimentConfig(sessions=1, minutes=6, workers=1, seed=0,
                           learner=LearnerConfig(l_min=60))
    data = record(cfg, cache=None)
    kinds = np.array([str(k) for k in data["kinds"]])
    passages = [i for i in interactions(list(kinds), data["things"], kinds != "none",
                                        corner_steps=cfg.corner_steps) if i.kind == "corner"]
    spans = turns(data["kinds"], data["things"], cfg.corner_steps)
    assert len(spans) == len(passages) > 0
    assert all(p.start <= a <= b < p.stop and kinds[a] == kinds[b] == "corner"
               for p, (a, b) in zip(passages, spans, strict=True))
    counts, marks = run(data, cfg.learner, cfg.corner_steps)
    assert sum(counts.values()) == len(spans)
    matched = counts["beside"] + counts["through"]
    assert marks["blind"] <= matched and marks["repeat"] <= matched
