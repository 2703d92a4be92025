"""``smcl summary``: the figures over several seeds' real ``smcl experiment --json`` runs."""

import json
import math
import subprocess

import pytest
from scipy import stats

from app.summary import compare, load_runs, summarize
from smcl.errors import InputError
from tests.conftest import SMCL, smcl_env

# two sessions of 4 minutes without consolidation: seeds 1 and 3 learn enough to score steps,
# seed 0 learns nothing (with it every seed's session 1 leaves concepts that act)
SEEDS = (0, 1, 3)
SHORT = ["--sessions", "2", "--learn-every", "2", "--minutes", "4", "--consolidate", "0"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``smcl experiment --json`` of a short protocol for each of `SEEDS`: their paths."""
    out = tmp_path_factory.mktemp("summary")
    paths = []
    for seed in SEEDS:
        path = out / f"seed{seed}.json"
        done = subprocess.run([*SMCL, "experiment", *SHORT, "--seed", str(seed), "--json",
                               str(path)],
                              cwd=out, env=smcl_env(), capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr
        paths.append(path)
    return paths


def _summary(paths, tmp_path, *extra):
    out = tmp_path / "summary.json"
    done = subprocess.run([*SMCL, "summary", *map(str, paths), "--json", str(out), *extra],
                          env=smcl_env(), capture_output=True, text=True, timeout=120)
    return done, (json.loads(out.read_text()) if done.returncode == 0 else None)


def test_summary_figures_are_those_of_the_runs(runs, tmp_path):
    done, summary = _summary(reversed(runs), tmp_path)
    assert done.returncode == 0, done.stderr
    results = [json.loads(p.read_text()) for p in runs]
    scored = [r["recognition"]["accuracy"] for r in results
              if r["recognition"]["accuracy"] is not None]
    assert len(scored) == 2, "the fixture's seeds no longer give two scored runs and one not"
    # rows in seed order, whatever order the files came in
    assert summary["seeds"] == list(SEEDS)
    rec = summary["recognition"]
    assert rec["seeds_scored"] == 2
    assert rec["mean"] == pytest.approx(sum(scored) / 2)
    half = stats.t.ppf(0.975, 1) * abs(scored[0] - scored[1]) / math.sqrt(2) / math.sqrt(2)
    assert rec["ci95"] == pytest.approx([rec["mean"] - half, rec["mean"] + half])
    # pooled over every scored step of every run, from their confusion matrices
    right = sum(r["recognition"]["confusion"].get(t, {}).get(t, 0) for r in results
                for t in r["recognition"]["confusion"])
    assert rec["samples"] == sum(r["recognition"]["samples"] for r in results) > 0
    assert rec["pooled"] == pytest.approx(right / rec["samples"])
    sessions = [s for r in results for s in r["learning_sessions"]]
    assert summary["learning_sessions"] == len(sessions) == len(SEEDS)
    assert summary["all_four"] == sum(s["basic_learned"] == 4 for s in sessions)
    assert summary["partial_per_session"] == pytest.approx(
        sum(s["partial"] for s in sessions) / len(sessions))
    for row, result in zip(summary["runs"], results, strict=True):
        assert row["accuracy"] == result["recognition"]["accuracy"]
        missing = {str(s["session"]): sorted({"cylinder", "cube", "wall", "corner"}
                                             - set(s["basic_types"]))
                   for s in result["learning_sessions"] if s["basic_learned"] < 4}
        assert row["missing"] == missing
    text = done.stdout
    for r in results:
        acc = r["recognition"]["accuracy"]
        assert (f"{100 * acc:.2f} %" if acc is not None else " - ") in text
    assert "(1 seed with no scored step left out)" in text
    assert f"{100 * rec['mean']:.2f} %  (95 % CI" in text
    assert "recognition at least the paper's" in text


def test_runs_of_another_protocol_or_the_same_seed_twice_are_refused(runs, tmp_path):
    other = json.loads(runs[1].read_text())
    other["protocol"].update(seed=7, minutes=5.0, workers=2)
    odd = tmp_path / "odd.json"
    odd.write_text(json.dumps(other))
    done, _ = _summary([runs[0], odd], tmp_path)
    assert done.returncode == 2
    assert "not of one protocol: minutes: 4.0 in" in done.stderr and "5.0 in" in done.stderr
    assert "workers" not in done.stderr  # workers change no result: they may differ
    done, _ = _summary([runs[0], runs[1], runs[0]], tmp_path)
    assert done.returncode == 2 and "seed 0 comes more than once" in done.stderr
    # a different seed and other workers only: one protocol
    other["protocol"]["minutes"] = 4.0
    odd.write_text(json.dumps(other))
    done, summary = _summary([runs[0], odd], tmp_path)
    assert done.returncode == 0, done.stderr
    assert summary["seeds"] == [0, 7] and summary["unwritten"] == []
    # a setting an older version did not write: compared among the runs that have it
    del other["protocol"]["velocity"]
    odd.write_text(json.dumps(other))
    done, summary = _summary([odd, runs[0]], tmp_path)
    assert done.returncode == 0, done.stderr
    assert summary["unwritten"] == ["velocity"] and summary["protocol"]["velocity"] == 0.0
    assert "settings some runs do not record (an older version): velocity" in done.stdout


def test_a_file_that_is_not_a_run_is_named(runs, tmp_path):
    broken = tmp_path / "broken.json"
    broken.write_text("{ not json")
    with pytest.raises(InputError, match="broken.json: not a JSON file"):
        load_runs([runs[0], broken])
    partial = json.loads(runs[1].read_text())
    del partial["recognition"]["confusion"]
    broken.write_text(json.dumps(partial))
    done, _ = _summary([broken], tmp_path)
    assert done.returncode == 2
    assert "broken.json: its recognition has no 'confusion'" in done.stderr
    with pytest.raises(InputError, match="missing.json: cannot be read"):
        load_runs([tmp_path / "missing.json"])
    with pytest.raises(InputError, match="no runs"):
        summarize([])


def test_the_results_in_the_docs_summarise_to_their_summary():
    """docs/results/*/: the runs the docs quote, and their summary, agree with each other."""
    from tests.conftest import REPO

    folders = sorted(p.parent for p in (REPO / "docs" / "results").glob("*/summary.json"))
    assert folders, "no docs/results/*/summary.json"
    for folder in folders:
        runs = sorted(folder.glob("seed-*.json"))
        summary = summarize(load_runs(runs), names=[p.name for p in runs])
        assert json.loads(json.dumps(summary)) == json.loads(
            (folder / "summary.json").read_text()), f"{folder}: rerun smcl summary"
        assert summary["seeds"] == [int(p.stem.removeprefix("seed-")) for p in runs]


def test_against_compares_seed_by_seed_with_runs_of_another_rule(runs, tmp_path):
    # seeds 1 and 3 again with the paper's most-active rule: the same learning, other winners
    other = []
    for seed in (1, 3):
        path = tmp_path / f"paper{seed}.json"
        done = subprocess.run([*SMCL, "experiment", *SHORT, "--seed", str(seed), "--prior",
                               "0", "--lookback", "none", "--json", str(path)],
                              cwd=tmp_path, env=smcl_env(), capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr
        other.append(path)
    done, summary = _summary(runs, tmp_path, "--against", *map(str, other))
    assert done.returncode == 0, done.stderr
    c = summary["against"]
    assert c["seeds"] == [1, 3] and c["only_here"] == [0] and c["only_against"] == []
    assert c["differ"] == {"lookback": [[2], []], "prior": [1e-05, 0.0]}
    ours = {json.loads(p.read_text())["protocol"]["seed"]: json.loads(p.read_text())
            for p in runs}
    theirs = [json.loads(p.read_text()) for p in other]
    changes = []
    for row, base in zip(c["rows"], theirs, strict=True):
        a = ours[row["seed"]]["recognition"]["accuracy"]
        b = base["recognition"]["accuracy"]
        assert (row["accuracy"], row["against"]) == (a, b)
        assert row["change"] == pytest.approx(a - b)
        changes.append(a - b)
        # the rule changes no activation: the learning is the same
        assert row["all_four"] == row["all_four_against"]
        assert row["partial"] == row["partial_against"]
    assert c["change"]["mean"] == pytest.approx(sum(changes) / 2)
    assert c["change"]["higher"] + c["change"]["lower"] + c["change"]["same"] == 2
    assert "settings that differ: lookback: [2] against []; prior: 1e-05 against 0.0" in \
        done.stdout
    assert "seeds only in these runs, left out: 0" in done.stdout
    with pytest.raises(InputError, match=r"no seed in common: \[0\] against \[1, 3\]"):
        compare(summarize(load_runs([runs[0]])), summarize(load_runs(other)))
    # a setting the baseline's runs do not record is named, not taken for a difference
    older = [json.loads(p.read_text()) for p in other]
    for run in older:
        del run["protocol"]["velocity"]
    c = compare(summarize(load_runs(runs)), summarize(older))
    assert "velocity" not in c["differ"] and c["one_sided"] == {"velocity": [0.0, None]}
    # against itself: no change on any seed
    done, summary = _summary(runs, tmp_path, "--against", *map(str, runs))
    c = summary["against"]
    assert c["change"]["mean"] == 0.0 and c["change"]["same"] == 2 and c["differ"] == {}
