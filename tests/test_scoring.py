import numpy as np
import pytest

from app.scoring import (
    Recognition,
    categorise,
    interactions,
    score_concept,
)
from smcl.errors import ConfigError


def truth_of(segments, total):
    """segments: list of (start, stop, kind, thing) in range; the rest is 'none' out of range."""
    kinds = ["none"] * total
    things = np.full(total, -1)
    in_range = np.zeros(total, bool)
    for a, b, k, th in segments:
        kinds[a:b] = [k] * (b - a)
        things[a:b] = th
        in_range[a:b] = True
    return kinds, things, in_range


def test_interactions_cut_and_merge_short_gaps():
    kinds, things, rng = truth_of(
        [(10, 50, "cube", 3), (55, 80, "cube", 3), (200, 260, "wall", 100), (260, 300, "cube", 4)],
        400,
    )
    inters = interactions(kinds, things, rng, merge_gap=10)
    assert [(i.start, i.stop, i.kind, i.thing) for i in inters] == [
        (10, 80, "cube", 3), (200, 260, "wall", 100), (260, 300, "cube", 4)
    ]
    with pytest.raises(ValueError, match="one entry per step"):
        interactions(kinds[:-1], things, rng)


def test_labels_and_categories():
    segs = [(100 * i, 100 * i + 60, "cube" if i % 2 else "wall", i) for i in range(10)]
    kinds, things, rng = truth_of(segs, 1000)
    inters = interactions(kinds, things, rng)
    walls = [(a - 5, b + 5) for a, b, k, _ in segs if k == "wall"]
    cubes_part = [(a, a + 20) for a, b, k, _ in segs if k == "cube"]
    concat = [(a, a + 170) for a, b, k, _ in segs if k == "wall"][:3]
    walls_again = [(a, b) for a, b, k, _ in segs if k == "wall"][:2]
    free = [(61, 95)]
    s = [
        score_concept(1, walls, kinds, rng, inters, n=5),
        score_concept(2, cubes_part, kinds, rng, inters, n=5),
        score_concept(3, concat, kinds, rng, inters, n=3),
        score_concept(4, walls_again, kinds, rng, inters, n=2),
        score_concept(5, free, kinds, rng, inters, n=2),
    ]
    assert s[0].label == "wall" and s[0].purity == 1.0 and s[0].coverage == 1.0
    assert s[1].label == "cube" and s[1].coverage == pytest.approx(20 / 60)
    cats = {c.id: c.category for c in categorise(s)}
    assert cats == {1: "basic", 2: "partial", 3: "extra", 4: "duplicate", 5: "unlabelled"}


def test_recognition_tally():
    r, other = Recognition(), Recognition()
    r.add("wall", "wall")
    r.add("wall", "cube")
    other.add("cube", "cube")
    r.merge(other)
    assert r.samples == 3 and r.accuracy == pytest.approx(2 / 3)
    assert r.as_dict()["confusion"] == {"cube": {"cube": 1}, "wall": {"cube": 1, "wall": 1}}
    assert Recognition().accuracy is None
    back = Recognition.from_dict(r.as_dict())
    assert (back.samples, back.correct, back.as_dict()) == (3, 2, r.as_dict())


def corner_passage_truth():
    """Wall 100 followed to a corner, the turn (30 steps at the corner), then wall 101."""
    kinds, things, rng = truth_of(
        [(100, 230, "wall", 100), (230, 245, "corner", 100), (245, 260, "corner", 101),
         (260, 400, "wall", 101), (600, 800, "wall", 102)],
        1000,
    )
    return kinds, things, rng


def test_a_corner_passage_is_one_interaction():
    kinds, things, rng = corner_passage_truth()
    inters = interactions(kinds, things, rng)
    assert [(i.start, i.stop, i.kind) for i in inters] == [(100, 400, "corner"), (600, 800, "wall")]
    # the reading before: each wall its own interaction, typed by its first step
    old = interactions(kinds, things, rng, corner_steps=0)
    assert [(i.start, i.stop, i.kind) for i in old] == [
        (100, 245, "wall"), (245, 400, "corner"), (600, 800, "wall")
    ]
    # too few corner steps between two walls: a brush, not a turn; the walls stay apart
    kinds2 = list(kinds)
    kinds2[236:260] = ["wall"] * 24
    brush = interactions(kinds2, things, rng)
    assert [(i.kind, i.start) for i in brush] == [("wall", 100), ("wall", 245), ("wall", 600)]


def test_a_concept_that_lives_through_the_turn_is_a_corner():
    kinds, things, rng = corner_passage_truth()
    inters = interactions(kinds, things, rng)
    turn = score_concept(1, [(150, 380)], kinds, rng, inters, n=3)   # 30 corner steps of 230
    assert turn.label == "corner" and turn.purity == 1.0
    assert turn.coverage == pytest.approx(230 / 300) and turn.spans == 1
    # an instance that sees only the last few corner steps votes wall with all of them
    after = score_concept(2, [(250, 400), (600, 750)], kinds, rng, inters, n=2)
    assert after.label == "wall" and after.purity == 1.0
    # by the step majority (corner_steps=0) the turn is a wall concept spanning two walls
    old_inters = interactions(kinds, things, rng, corner_steps=0)
    old = score_concept(1, [(150, 380)], kinds, rng, old_inters, n=3, corner_steps=0)
    assert old.label == "wall" and old.spans == 2
    cats = {c.id: c.category for c in categorise([turn, after])}
    assert cats == {1: "basic", 2: "basic"}


def test_one_vote_per_occurrence_lets_several_short_walls_outvote_a_long_corner():
    # one corner passage (300 in-range steps, all voting corner) and two plain walls of 200
    # and 90 steps
    kinds, things, rng = truth_of(
        [(100, 230, "wall", 100), (230, 245, "corner", 100), (245, 260, "corner", 101),
         (260, 400, "wall", 101), (600, 800, "wall", 102), (1100, 1190, "wall", 103)],
        1300,
    )
    inters = interactions(kinds, things, rng)
    occurrences = [(100, 400), (600, 800), (1100, 1190)]
    by_steps = score_concept(1, occurrences, kinds, rng, inters, n=3)
    assert by_steps.label == "corner" and by_steps.purity == pytest.approx(300 / 590)
    by_occurrence = score_concept(1, occurrences, kinds, rng, inters, n=3, vote="occurrences")
    assert by_occurrence.label == "wall" and by_occurrence.purity == pytest.approx(2 / 3)
    # each occurrence votes for its own majority: a corner passage still votes corner
    alone = score_concept(2, [(100, 400)], kinds, rng, inters, n=1, vote="occurrences")
    assert alone.label == "corner" and alone.purity == 1.0
    with pytest.raises(ConfigError, match="vote must be one of"):
        score_concept(3, occurrences, kinds, rng, inters, vote="frames")
