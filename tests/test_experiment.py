import copy
import json
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from app import experiment
from app.experiment import ExperimentConfig, RecognitionLog, run_experiment, session_seed
from app.scoring import TYPES, interactions
from app.session import Observer, Session
from app.world import WorldConfig
from smcl import ConfigError, LearnerConfig


class Spy:
    """A learner stand-in that keeps every input it is given."""

    def __init__(self):
        self.inputs = []

    def update(self, x):
        self.inputs.append(x)
        return []


class Records(Observer):
    def __init__(self):
        self.sm, self.activations, self.truth = [], [], []

    def on_step(self, s, record, events):
        self.sm.append(record.sm)
        self.activations.append(dict(record.activations))
        self.truth.append(record.info["nearest_type"])


def test_learner_inputs_are_the_sensorimotor_vector_and_carry_no_ground_truth():
    streams, truths = [], []
    # what ground truth reports changes with truth_range; the learner must not see a difference
    for truth_range in (0.05, 0.5):
        spy, rec = Spy(), Records()
        with Session(WorldConfig(truth_range=truth_range), seed=3, learner=spy,
                     observers=[rec]) as s:
            s.run(steps=600)
        assert all(isinstance(x, np.ndarray) and x.shape == (10,) for x in spy.inputs)
        np.testing.assert_array_equal(np.array(spy.inputs), np.array(rec.sm))
        streams.append(np.array(spy.inputs))
        truths.append(rec.truth)
    np.testing.assert_array_equal(streams[0], streams[1])
    assert truths[0] != truths[1]  # the ground truth did differ between the two runs


# a short protocol: 4-minute sessions, and concepts from 3 s on (l_min = 60) so that a few
# minutes hold enough recurrences to learn from
CFG = ExperimentConfig(sessions=2, learn_every=2, minutes=4, workers=1, seed=1,
                       learner=LearnerConfig(l_min=60))


@pytest.fixture(scope="module")
def learned():
    """One 4-minute learning session (session 1 of the short protocol)."""
    return experiment._learn(CFG, 1)


def test_short_protocol_learns_labelled_concepts_and_scores_recognition(learned, tmp_path):
    result = run_experiment(CFG, progress=False)
    (row,) = result["learning_sessions"]
    assert row["session"] == 1 and row["concepts"], "no long-term concept learned in 4 minutes"
    for c in row["concepts"]:
        assert c["label"] in (*TYPES, "none") and c["kind"] == "sensorimotor"
        assert c["n"] >= CFG.consolidate and c["length"] >= CFG.learner.l_min
    # promoted by their matches (n > n_min), or moved as the session ended (consolidated)
    assert sum(c["n"] <= CFG.learner.n_min for c in row["concepts"]) == \
        learned[0].stats["consolidated"]
    # the protocol learns exactly what the same session learns on its own (same seed)
    _, _, _, scores = learned
    assert [(c["id"], c["n"], c["label"]) for c in row["concepts"]] == [
        (s.id, s.n, s.label) for s in scores
    ]
    rec = result["recognition"]
    assert rec["samples"] > 0
    total = sum(sum(row.values()) for row in rec["confusion"].values())
    correct = sum(rec["confusion"].get(t, {}).get(t, 0) for t in rec["confusion"])
    assert total == rec["samples"] and rec["accuracy"] == pytest.approx(correct / total)
    assert result["sim_seconds"] == pytest.approx(2 * 4 * 60)
    path = tmp_path / "out.json"
    experiment.write_json(result, path)
    protocol = json.loads(path.read_text())["protocol"]
    assert protocol["sessions"] == 2 and protocol["velocity"] == CFG.behavior.velocity
    assert protocol["part_ratio"] is None
    assert "recognition accuracy" in experiment.format_table(result)
    assert protocol["share_margin"] == CFG.behavior.share_margin == 50
    assert "then share past 50 samples of context)" in experiment.format_table(result)
    plain = copy.deepcopy(result)
    plain["protocol"]["share_margin"] = 0
    assert "samples of context" not in experiment.format_table(plain)
    lc = CFG.learner
    assert (protocol["grow_min"], protocol["zeta"], protocol["alpha"], protocol["l_min"]) == (
        lc.grow_min, lc.zeta, lc.alpha, lc.l_min)
    table = experiment.format_table(result)
    assert f"zeta {lc.zeta:g}, alpha {lc.alpha:g}, L_min {lc.l_min}," in table
    assert f"grow: True (from {lc.grow_min} instances)" in table
    assert protocol["explained"] == lc.explained
    assert f"explained by: {lc.explained}," in table
    assert (protocol["split"], protocol["split_active"]) == (lc.split, lc.split_active)
    assert "split: False" in table and "exemplars a side" not in table
    shown = copy.deepcopy(result)
    assert protocol["split_mu"] == lc.split_mu
    shown["protocol"].update(split=True, split_min=4, split_active=0.3, split_depth=2)
    assert "split: True (from 4 exemplars a side, moving from 0.3, depth 2, mu from center)" \
        in experiment.format_table(shown)
    del shown["protocol"]["split_mu"]  # runs before session 25: their splits' mu from pairs
    assert "depth 2, mu from pairs)" in experiment.format_table(shown)
    # what the session met, from its ground truth: its interactions per type
    met = interactions(learned[1].kinds, learned[1].things, learned[1].in_range,
                       corner_steps=CFG.corner_steps)
    assert row["met"] == {k: sum(i.kind == k for i in met) for k in TYPES}
    assert sum(row["met"].values()) == len(met) > 0
    assert "/".join(str(row["met"][k]) for k in TYPES) in experiment.format_table(result)


def test_partial_over_full_counts_steps_where_both_are_active():
    """A step is contested when a partial and the basic concept of the winner's label are active."""
    from smcl.concept_behavior import ConceptBehaviorConfig

    config = ConceptBehaviorConfig(prior=0.0, lookback=())  # the most active one wins

    def behavior(cid, a):
        return SimpleNamespace(name=f"concept-{cid}", activation=a, config=config,
                               concept=SimpleNamespace(id=cid, n=1))

    labels = {"concept-1": "cube", "concept-2": "cube", "concept-3": "wall"}
    categories = {"concept-1": "basic", "concept-2": "partial", "concept-3": "basic"}
    full, part, wall = behavior(1, 0.0), behavior(2, 0.0), behavior(3, 0.0)
    log = RecognitionLog(labels, categories, floor=0.1, behaviors=[full, part, wall])
    steps = [  # (full, partial, wall activations, truth)
        (0.40, 0.45, 0.20, "cube"),   # contested, the partial wins
        (0.45, 0.40, 0.20, "cube"),   # contested, the full one wins
        (0.45, 0.05, 0.20, "cube"),   # the partial is not active: not contested
        (0.20, 0.30, 0.45, "wall"),   # the wall wins: no cube contest
        (0.40, 0.45, 0.20, "none"),   # nothing in range: not counted at all
    ]
    for a_full, a_part, a_wall, truth in steps:
        full.activation, part.activation, wall.activation = a_full, a_part, a_wall
        log.on_step(None, SimpleNamespace(info={"nearest_type": truth}), [])
    assert (log.contested, log.partial_over_full, log.partial_higher) == (2, 1, 1)
    assert log.partial_clear == 1  # 0.05 above the full one: far beyond the rule's tie
    assert log.tally.samples == 4 and log.tally.correct == 4


class Distances(Observer):
    """Every concept behavior's distance over each multiple of its track length, per step."""

    def __init__(self, behaviors, lookback):
        self.behaviors, self.lookback, self.over = behaviors, lookback, []

    def on_step(self, s, record, events):
        self.over.append({b.name: {m: b.distance_over(m) for m in self.lookback}
                          for b in self.behaviors})


@pytest.mark.parametrize("prior, lookback", [(0.0, ()), (1e-5, ()), (1e-5, (2, 4))])
def test_recognition_comes_from_the_concepts_real_activations(learned, prior, lookback):
    """Run an evaluation session, recording every activation, and recount by hand.

    With ``prior = 0`` the most active concept recognises (the paper); with a prior alone the
    active one with the least ``d - prior ln n``, ``d`` recovered from the activation
    ``1 / (1 + e^d)``; with a lookback (the default) the concepts within ``tie`` of the least
    ``d`` are narrowed by their recorded distances over 2 s, then 4 s, before the prior.
    """
    learner, _, _, scores = learned
    labels = {f"concept-{s.id}": s.label for s in scores}
    counts = {f"concept-{c.id}": c.n for c in learner.long_term}
    from app.behaviors import Avoid, Wander
    from smcl.concept_behavior import ConceptBehavior, ConceptBehaviorConfig

    rec = Records()
    config = ConceptBehaviorConfig(prior=prior, lookback=lookback)
    concepts = [ConceptBehavior(c, 8, 2, config) for c in learner.long_term]
    log = RecognitionLog(labels, {}, floor=0.1, behaviors=concepts)
    over = Distances(concepts, lookback)
    with Session(CFG.world, seed=session_seed(CFG.seed, 2),
                 behaviors=[Avoid(), Wander(), *concepts], observers=[rec, over, log]) as s:
        s.run(minutes=2)
    samples = correct = looked_back = 0
    for acts, longer, t in zip(rec.activations, over.over, rec.truth, strict=True):
        active = {n: a for n, a in acts.items() if n in labels and a > 0.1}
        if t == "none" or not active:
            continue
        samples += 1
        d = {n: np.log((1 - a) / a) for n, a in active.items()}
        tied = list(active)
        if lookback:
            tied = [n for n in active if d[n] <= min(d.values()) + config.tie]
            for m in lookback:
                if len(tied) > 1 and all(longer[n][m] is not None for n in tied):
                    looked_back += 1
                    least = min(longer[n][m] for n in tied)
                    tied = [n for n in tied if longer[n][m] <= least + config.tie]
        if prior == 0:
            winner = max(tied, key=active.get)
        else:
            winner = min(tied, key=lambda n: d[n] - prior * np.log(max(counts[n], 1)))
        correct += labels[winner] == t
    assert samples == log.tally.samples > 0
    assert correct == log.tally.correct
    if lookback:
        assert looked_back > 0  # the session has near-ties, so the rule was exercised


def test_protocol_numbers_are_validated():
    with pytest.raises(ConfigError, match="sessions"):
        ExperimentConfig(sessions=0)
    with pytest.raises(ConfigError, match="memory"):
        ExperimentConfig(memory="forever")
    with pytest.raises(ConfigError, match="minutes"):
        ExperimentConfig(minutes=float("inf"))
    with pytest.raises(ConfigError, match="learn_minutes"):
        ExperimentConfig(learn_minutes=0)
    cfg = ExperimentConfig(sessions=50, learn_every=10)
    assert cfg.learning_sessions == [1, 11, 21, 31, 41]
    assert cfg.block_of(10) == 1 and cfg.block_of(11) == 11 and cfg.block_of(50) == 41


def test_learning_sessions_can_run_longer_than_evaluation_sessions():
    from dataclasses import replace

    learner, truth, summary, _ = experiment._learn(replace(CFG, learn_minutes=1.5), 1)
    assert learner.t == len(truth.kinds) == 1.5 * 60 * 20
    assert summary["sim_seconds"] == pytest.approx(90)
    # the first learning session alone may run longer: the protocol's sessions 1 and 3 of 4
    cfg = replace(CFG, sessions=4, minutes=0.5, learn_minutes=1.0, first_learn_minutes=1.5)
    result = run_experiment(cfg, progress=False)
    assert [s["session"] for s in result["learning_sessions"]] == [1, 3]
    assert result["sim_seconds"] == pytest.approx((1.5 + 1.0 + 2 * 0.5) * 60)
    assert result["protocol"]["first_learn_minutes"] == 1.5
    assert "for 1 minutes (1.5 the first)" in experiment.format_table(result)
    assert replace(CFG, learn_minutes=1.0).minutes_of(1) == 1.0  # default: like the others
    with pytest.raises(ConfigError, match="first_learn_minutes must be a positive number"):
        replace(CFG, first_learn_minutes=-1.0)


def test_two_workers_give_the_serial_result_and_report_every_session(capsys):
    from dataclasses import replace

    # two blocks: learning sessions 1 and 3 (4 minutes), evaluation sessions 2 and 4
    cfg = replace(CFG, sessions=4, learn_every=2, minutes=1.5, learn_minutes=4)
    serial = run_experiment(cfg, progress=False)
    capsys.readouterr()
    pooled = run_experiment(replace(cfg, workers=2), progress=True)
    lines = capsys.readouterr().err.splitlines()
    assert serial["recognition"]["samples"] > 0, "nothing recognised: the comparison is empty"
    for result in (serial, pooled):
        result.pop("wall_seconds")
        result["protocol"].pop("workers")
    assert pooled == serial
    # not a terminal: one line per finished session, counted in order, each session once
    assert [line.split()[1] for line in lines] == [f"{i}/4" for i in range(1, 5)]
    said = sorted(int(line.split()[-1]) for line in lines)
    assert said == [1, 2, 3, 4]
    assert sum("learned in session" in line for line in lines) == 2


def test_lifelong_memory_carries_concepts_across_learning_sessions(learned):
    learner, truth, _, _ = copy.deepcopy(learned)
    first = {c.id for c in learner.long_term}
    learner, truth, summary, scores = experiment._learn(CFG, 2, learner, truth)
    assert learner.t == len(truth.kinds) == 2 * 4 * 60 * 20
    assert first, "nothing learned in the first session"
    assert first <= {c.id for c in learner.long_term}  # nothing learned first is forgotten
    assert len(scores) == len(learner.long_term)
    # the second session's encounters are its own, not the first's again
    start = 4 * 60 * 20
    met = interactions(truth.kinds[start:], truth.things[start:], truth.in_range[start:],
                       corner_steps=CFG.corner_steps)
    assert summary["met"] == {k: sum(i.kind == k for i in met) for k in TYPES}


def test_save_writes_one_verifiable_recording_per_session(tmp_path):
    import os
    import subprocess

    from app.cli import main

    out = tmp_path / "rec"
    code = main(["experiment", "--sessions", "2", "--learn-every", "2", "--minutes", "0.5",
                 "--workers", "1", "--quiet", "--save", str(out), "--json",
                 str(tmp_path / "r.json")])
    assert code == 0
    files = sorted(p.name for p in out.iterdir())
    assert files == ["session-01.rrd", "session-02.rrd"]
    rerun = os.path.join(os.path.dirname(sys.executable), "rerun")
    for name in files:
        done = subprocess.run([rerun, "rrd", "verify", str(out / name)], capture_output=True,
                              text=True, env={**os.environ, "CI": "1"}, timeout=120)
        assert done.returncode == 0, done.stdout + done.stderr
    assert json.loads((tmp_path / "r.json").read_text())["sim_seconds"] == pytest.approx(60)


def test_adapting_evaluation_sessions_accommodate_a_copy_of_the_concepts(learned):
    """--adapt: a disabled learner in the evaluation session; the learned concepts stay as they
    were (each session adapts its own copy)."""
    from dataclasses import replace

    learner, _, _, scores = learned
    concepts = learner.long_term
    before = [(c.n, len(c.exemplars)) for c in concepts]
    labels = {f"concept-{s.id}": s.label for s in scores}
    cfg = replace(CFG, minutes=2, adapt=True)
    out = experiment._evaluate((cfg, 2, concepts, labels, {}, {}))
    assert out["tally"].samples > 0
    assert [(c.n, len(c.exemplars)) for c in concepts] == before


def test_lifelong_rows_count_each_concept_in_the_session_that_learned_it():
    from app.scoring import ConceptScore

    def outcome(session, cats):
        scores = [ConceptScore(i, label, 1.0, 0.8, 1.0, 4, 200, cat)
                  for i, (label, cat) in cats.items()]
        concepts = [SimpleNamespace(kind="sensorimotor", n=4, length=200, dims=(2, 9))
                    for _ in scores]
        return experiment.Learned(session, concepts, scores, concepts, scores, {}, {})

    learned = {
        1: outcome(1, {0: ("cube", "basic"), 1: ("wall", "partial")}),
        11: outcome(11, {0: ("cube", "basic"), 1: ("wall", "partial"), 2: ("wall", "basic"),
                         3: ("cylinder", "partial")}),
    }
    cfg = ExperimentConfig(sessions=20, memory="lifelong", workers=1)
    rows = experiment.learning_rows(cfg, learned)
    assert [r["basic_learned"] for r in rows] == [1, 2]      # types held after the session
    assert [r["partial"] for r in rows] == [1, 1]            # wall in 1, cylinder in 11
    assert rows[1]["held"] == {"basic": 2, "partial": 2, "extra": 0, "duplicate": 0}
    assert [c["new"] for c in rows[1]["concepts"]] == [False, False, True, True]
    blocks = experiment.learning_rows(ExperimentConfig(sessions=20, memory="blocks", workers=1),
                                      learned)
    assert [r["partial"] for r in blocks] == [1, 2]           # a fresh learner: all new



def test_recognition_flags_reach_the_behaviors_config():
    import argparse

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    default = experiment.config_from_args(parser.parse_args([])).behavior
    assert (default.lookback, default.tie) == ((2,), 1e-3)
    paper = experiment.config_from_args(
        parser.parse_args(["--prior", "0", "--lookback", "none"])).behavior
    assert (paper.prior, paper.lookback) == (0.0, ())
    longer = experiment.config_from_args(
        parser.parse_args(["--lookback", "2,4,8", "--tie", "1e-9"])).behavior
    assert (longer.lookback, longer.tie) == ((2, 4, 8), 1e-9)
    with pytest.raises(SystemExit):
        parser.parse_args(["--lookback", "2,four"])
    with pytest.raises(ConfigError, match="lookback"):
        experiment.config_from_args(parser.parse_args(["--lookback", "1"]))


def test_working_memory_and_memory_order_flags_reach_the_learner_config():
    import argparse

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    default = experiment.config_from_args(parser.parse_args([])).learner
    assert default.working_memory_size == ExperimentConfig().learner.working_memory_size
    paper = experiment.config_from_args(parser.parse_args(["--working-memory", "10"])).learner
    assert paper.working_memory_size == 10
    with pytest.raises(ConfigError, match="^--working-memory must be at least 1"):
        experiment.config_from_args(parser.parse_args(["--working-memory", "0"]))
    assert default.memory_order == LearnerConfig().memory_order
    paper = experiment.config_from_args(parser.parse_args(["--memory-order", "long_first"]))
    assert paper.learner.memory_order == "long_first"
    with pytest.raises(SystemExit):
        parser.parse_args(["--memory-order", "short_first"])


def test_grow_min_zeta_and_alpha_flags_reach_the_learner_config():
    import argparse

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    default = experiment.config_from_args(parser.parse_args([])).learner
    assert default.grow_min == LearnerConfig().grow_min
    cfg = experiment.config_from_args(parser.parse_args(["--grow-min", "5"])).learner
    assert cfg.grow_min == 5
    with pytest.raises(ConfigError, match="^--grow-min must be an integer >= 1"):
        experiment.config_from_args(parser.parse_args(["--grow-min", "0"]))
    assert (default.zeta, default.alpha) == (LearnerConfig().zeta, LearnerConfig().alpha)
    cfg = experiment.config_from_args(parser.parse_args(["--zeta", "0.25", "--alpha", "0.2"]))
    assert (cfg.learner.zeta, cfg.learner.alpha, cfg.learner.w_hat) == (0.25, 0.2, 24)
    # alpha left out follows zeta, as in the paper
    assert experiment.config_from_args(parser.parse_args(["--zeta", "0.25"])).learner.w_hat == 30
    with pytest.raises(ConfigError, match=r"^--zeta must lie in \(0, 1\]"):
        experiment.config_from_args(parser.parse_args(["--zeta", "0"]))
    with pytest.raises(ConfigError, match=r"^--alpha must lie in \(0, 1\)"):
        experiment.config_from_args(parser.parse_args(["--alpha", "1.5"]))
    assert default.explained == LearnerConfig().explained == "stretch"
    cfg = experiment.config_from_args(parser.parse_args(["--explained", "dimensions"]))
    assert cfg.learner.explained == "dimensions"


def test_share_margin_flag_reaches_the_behavior_config():
    import argparse

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    from smcl.concept_behavior import ConceptBehaviorConfig

    default = experiment.config_from_args(parser.parse_args([])).behavior
    assert default.share_margin == ConceptBehaviorConfig().share_margin
    cfg = experiment.config_from_args(parser.parse_args(["--share-margin", "50"]))
    assert cfg.behavior.share_margin == 50
    with pytest.raises(ConfigError, match="^--share-margin must be an integer >= 0"):
        experiment.config_from_args(parser.parse_args(["--share-margin", "-1"]))


def test_part_ratio_flag_reaches_the_fold_and_is_validated(learned, monkeypatch):
    import argparse

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    assert experiment.config_from_args(parser.parse_args([])).part_ratio is None
    cfg = experiment.config_from_args(parser.parse_args(["--merge-partials", "--part-ratio",
                                                         "0.7"]))
    assert cfg.merge_partials and cfg.part_ratio == 0.7
    for bad in (0, 1.2, True):
        with pytest.raises(ConfigError, match="part_ratio"):
            ExperimentConfig(part_ratio=bad)
    # the protocol hands the ratio to the fold
    seen = {}

    def fold(concepts, **kwargs):
        seen.update(kwargs)
        return list(concepts), {}

    monkeypatch.setattr(experiment, "merge_subsumed", fold)
    learner, truth, summary, scores = learned
    from dataclasses import replace

    experiment._outcome(replace(CFG, merge_partials=True, part_ratio=0.7), 1, learner, truth,
                        summary, scores)
    assert seen["part_ratio"] == 0.7


def test_velocity_flag_reaches_the_behaviors_config():
    import argparse

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    assert experiment.config_from_args(parser.parse_args([])).behavior.velocity == 0.0
    cfg = experiment.config_from_args(parser.parse_args(["--velocity", "3"]))
    assert cfg.behavior.velocity == 3.0
    with pytest.raises(ConfigError, match="velocity"):
        experiment.config_from_args(parser.parse_args(["--velocity", "-1"]))


def test_defer_parts_finds_parts_without_truth_and_wires_them_into_evaluation(learned,
                                                                              monkeypatch):
    import argparse
    from dataclasses import replace

    from smcl.subsumption import find_parts

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    assert not experiment.config_from_args(parser.parse_args([])).defer_parts
    cfg = experiment.config_from_args(parser.parse_args(
        ["--defer-parts", "--containment", "1.5", "--defer-length", "0.8"]))
    assert (cfg.defer_parts, cfg.containment, cfg.defer_length) == (True, 1.5, 0.8)
    for kw in ({"containment": 0}, {"containment": float("inf")}, {"defer_length": 1.1},
               {"defer_parts": 1}):
        with pytest.raises(ConfigError, match=next(iter(kw))):
            ExperimentConfig(**kw)
    with pytest.raises(ConfigError, match="--containment"):
        experiment.config_from_args(parser.parse_args(["--containment", "-1"]))
    learner, truth, summary, scores = learned
    cfg = replace(CFG, defer_parts=True, containment=1e3, defer_length=1.0)
    outcome = experiment._outcome(cfg, 1, learner, truth, summary, scores)
    # the learner's own memory, judged on its exemplars: the same map find_parts gives
    assert outcome.parts == find_parts(learner.long_term, CFG.learner.n_sensors,
                                       containment=1e3, length_ratio=1.0)
    assert outcome.parts, "so loose a containment makes a shorter concept part of a longer"
    assert experiment._outcome(CFG, 1, learner, truth, summary, scores).parts == {}
    # evaluation makes each part's behavior defer to its whole's
    links = []
    real = experiment.ConceptBehavior

    class Recording(real):
        def defer_to(self, *wholes):
            links.append((self.concept.id, tuple(w.concept.id for w in wholes)))
            super().defer_to(*wholes)

    monkeypatch.setattr(experiment, "ConceptBehavior", Recording)
    labels = {f"concept-{s.id}": s.label for s in scores}
    experiment._evaluate((replace(cfg, minutes=0.1), 2, outcome.concepts, labels, {},
                          outcome.parts))
    assert sorted(links) == sorted(outcome.parts.items())
    # the table and the JSON say which concepts deferred, and how they line up with the scoring
    (row,) = experiment.learning_rows(cfg, {1: outcome})
    assert row["parts"] == {str(p): list(w) for p, w in outcome.parts.items()}
    score = {s.id: s for s in scores}
    assert row["parts_scored"]["partial"] == sum(score[p].category == "partial"
                                                 for p in outcome.parts)


def test_split_flags_reach_the_learner_config():
    import argparse

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    default = experiment.config_from_args(parser.parse_args([])).learner
    # the protocol's concepts split (since session 25); the learner's own default does not
    assert (default.split, default.split_min, default.split_active, default.split_depth,
            default.split_mu) == (True, LearnerConfig().split_min,
                                  LearnerConfig().split_active, None, "center")
    assert ExperimentConfig().learner.split is True and LearnerConfig().split is False
    assert experiment.config_from_args(parser.parse_args(["--no-split"])).learner.split is False
    cfg = experiment.config_from_args(parser.parse_args(
        ["--split", "--split-min", "4", "--split-active", "0.3", "--split-depth", "2",
         "--split-mu", "pairs"])).learner
    assert (cfg.split, cfg.split_min, cfg.split_active, cfg.split_depth, cfg.split_mu) == (
        True, 4, 0.3, 2, "pairs")
    with pytest.raises(ConfigError, match="split-active"):
        experiment.config_from_args(parser.parse_args(["--split", "--split-active", "-1"]))


def test_label_vote_flag_reaches_the_scoring_of_a_real_session(learned):
    import argparse
    from collections import Counter

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    assert experiment.config_from_args(parser.parse_args([])).label_vote == "steps"
    cfg = experiment.config_from_args(parser.parse_args(["--label-vote", "occurrences"]))
    assert cfg.label_vote == "occurrences"
    with pytest.raises(ConfigError, match="label_vote must be one of"):
        ExperimentConfig(label_vote="frames")
    learner, truth, _, by_steps = learned
    by_occurrence = experiment.score_long_term(learner, truth, CFG.corner_steps, "occurrences")
    assert [s.id for s in by_occurrence] == [s.id for s in by_steps]
    for concept, score in zip(learner.long_term, by_occurrence, strict=True):
        votes = Counter()
        for a, b in concept.occurrences:  # each occurrence's own majority, as the scoring counts
            own = Counter(truth.kinds[t] for t in range(a, b) if truth.in_range[t])
            if own["corner"] >= CFG.corner_steps:
                own = Counter(corner=1)
            elif own["corner"]:
                own["wall"] += own.pop("corner")
            if own:
                votes[own.most_common(1)[0][0]] += 1
        label, count = votes.most_common(1)[0]
        assert (score.label, score.purity) == (label, count / sum(votes.values()))


def test_consolidation_at_the_end_of_a_learning_session_moves_short_term_concepts():
    """--consolidate N: the same session, and then SM's concepts of N instances or more in LM."""
    from dataclasses import replace

    assert CFG.consolidate == 2  # the default
    plain, _, _, _ = experiment._learn(replace(CFG, consolidate=0), 1)
    short = [(c.id, c.n) for c in plain.short_term]
    assert short, "nothing left in short-term memory: the comparison is empty"

    from conftest import QuietObserver

    class Probe(QuietObserver):
        def __init__(self):
            self.calls = []

        def on_events(self, session, events):
            self.calls.append((session.step_count, list(events)))

    probe = Probe()
    learner, truth, summary, scores = experiment._learn(replace(CFG, consolidate=2), 1,
                                                        observers=[probe])
    assert learner.t == plain.t
    assert [c.id for c in learner.long_term] == [c.id for c in plain.long_term] + [
        i for i, _ in short]
    assert learner.short_term == []
    assert [s.id for s in scores] == [c.id for c in learner.long_term]
    ((step, events),) = probe.calls  # once, after the last step
    assert step == plain.t
    assert [(e.concept_id, e.n) for e in events] == short
    most = max(n for _, n in short)
    strict, _, _, _ = experiment._learn(replace(CFG, consolidate=most + 1), 1)
    assert [c.id for c in strict.long_term] == [c.id for c in plain.long_term]
    with pytest.raises(ConfigError, match="consolidate must be an integer >= 0"):
        replace(CFG, consolidate=-1)
    with pytest.raises(ConfigError, match="consolidate_length must be an integer >= 0"):
        replace(CFG, consolidate_length=1.5)
    # a length no short-term concept reaches moves none
    longest = max(c.length for c in plain.short_term)
    picky, _, _, _ = experiment._learn(replace(CFG, consolidate_length=longest + 1), 1)
    assert [c.id for c in picky.long_term] == [c.id for c in plain.long_term]
    import argparse

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    assert experiment.config_from_args(parser.parse_args([])).consolidate == \
        ExperimentConfig().consolidate
    args = parser.parse_args(["--consolidate", "3", "--consolidate-length", "150"])
    cfg = experiment.config_from_args(args)
    assert (cfg.consolidate, cfg.consolidate_length) == (3, 150)
    table = experiment.format_table(run_experiment(replace(CFG, sessions=1, minutes=0.5,
                                                           consolidate_length=150),
                                                   progress=False))
    assert "consolidate: 2 (from 150 samples)" in table


def test_consolidation_can_leave_the_parts_of_long_term_concepts_in_short_term_memory():
    """--consolidate-skip-parts: SM's concepts that LM holds as parts (find_parts) stay in SM."""
    from dataclasses import replace

    from smcl.subsumption import find_parts

    assert ExperimentConfig().consolidate_skip_parts is False  # the default: parts move too
    cfg = replace(CFG, seed=3, minutes=6)  # a session whose LM holds some of SM's concepts
    plain, _, _, _ = experiment._learn(replace(cfg, consolidate=0), 1)
    short, long = list(plain.short_term), list(plain.long_term)
    assert short and long, "an empty memory: nothing to tell apart"
    # the learner's own memories decide, wholes from long-term memory only
    parts = find_parts(short + long, cfg.learner.n_sensors, containment=cfg.containment,
                       length_ratio=cfg.defer_length, wholes={c.id for c in long})
    held = {c.id for c in short if c.id in parts}
    skip = replace(cfg, consolidate_skip_parts=True)
    assert experiment._held_parts(skip, plain) == held
    assert experiment._held_parts(cfg, plain) == set()
    assert held, "no short-term concept is part of a long-term one: the test would be empty"
    assert held != {c.id for c in short}, "every short-term concept is a part: nothing moves"
    learner, _, _, scores = experiment._learn(skip, 1)
    assert [c.id for c in learner.long_term] == [c.id for c in long] + [
        c.id for c in short if c.id not in held]
    assert {c.id for c in learner.short_term} == held
    assert [s.id for s in scores] == [c.id for c in learner.long_term]
    import argparse

    parser = argparse.ArgumentParser()
    experiment.add_arguments(parser)
    assert experiment.config_from_args(
        parser.parse_args(["--consolidate-skip-parts"])).consolidate_skip_parts is True
    assert experiment.config_from_args(parser.parse_args([])).consolidate_skip_parts is False
    result = run_experiment(replace(skip, sessions=1, minutes=0.5), progress=False)
    assert result["protocol"]["consolidate_skip_parts"] is True
    assert "consolidate: 2 (not parts of long-term concepts)" in experiment.format_table(result)


def test_a_stop_request_ends_the_run_between_sessions_even_if_its_interrupt_was_lost():
    """`stop` is asked between sessions: a signal whose KeyboardInterrupt Python swallowed
    (raised inside an at-fork hook as the pool forks a worker) still stops the run."""
    import os
    import signal
    from dataclasses import replace

    from app.cli import _interruptible

    with pytest.raises(KeyboardInterrupt), _interruptible() as requested:
        assert requested() is None
        os.kill(os.getpid(), signal.SIGTERM)  # the handler runs before the next line
    assert requested() == "SIGTERM"

    asked = []

    def stop():
        asked.append(True)
        return "SIGTERM"  # as if the handler had recorded it and its exception was lost

    with pytest.raises(KeyboardInterrupt, match="SIGTERM"):
        experiment.run_experiment(replace(CFG, sessions=4, learn_every=2, minutes=1),
                                  progress=False, stop=stop)
    assert len(asked) == 1  # asked once learning session 1 was done; nothing evaluated
