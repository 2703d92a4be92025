"""Many seeds of the protocol at once: ``smcl summary RUN.json ...``.

One run of ``smcl experiment`` is one seed, and seeds differ by several points of recognition
(the learning session that starts a block may or may not meet every type). This reads the
``--json`` files of runs of one protocol that differ only in their seed, and prints one row a
seed beside the figures over all of them: the mean recognition with a 95 % confidence interval
over seeds (Student's t), recognition pooled over every scored step, the learning sessions that
hold all four basic concepts, partial and extra concepts a learning session, how often a partial
concept is recognised over its full one, and the wall time, against the paper's figures and the
issue's targets. ``--against BASE.json ...`` compares them seed by seed with baseline runs of
another protocol (the mean change with a paired 95 % confidence interval, the seeds higher and
lower). ``--json PATH`` writes the same as JSON.

Runs of different protocols are refused, naming the settings that differ (``workers`` may
differ: it changes the wall time, never a result), and so is a seed given twice.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy import stats

from app.scoring import TYPES, Recognition
from smcl.errors import InputError

#: settings that may differ between the runs summarised: they change no result
FREE = frozenset({"seed", "workers"})
#: the issue's targets beyond the paper's figures
TARGET_ACCURACY = 0.95
TARGET_PARTIAL = 0.5


def load_runs(paths) -> list[dict]:
    """Read the ``smcl experiment --json`` files at `paths`.

    Raises
    ------
    InputError
        If a file cannot be read, is not JSON, or lacks a field the summary needs; the message
        names the file and the field.
    """
    runs = []
    for path in paths:
        path = Path(path)
        try:
            run = json.loads(path.read_text())
        except OSError as exc:
            raise InputError(f"{path}: cannot be read ({exc.strerror or exc})") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: not a JSON file ({exc})") from None
        _check_run(run, path)
        runs.append(run)
    return runs


def _check_run(run, path) -> None:
    if not isinstance(run, dict):
        raise InputError(f"{path}: not the JSON of smcl experiment (an object at the top)")
    for key in ("protocol", "learning_sessions", "recognition", "wall_seconds"):
        if key not in run:
            raise InputError(f"{path}: not the JSON of smcl experiment (no {key!r})")
    if "seed" not in run["protocol"]:
        raise InputError(f"{path}: its protocol has no 'seed'")
    for key in ("accuracy", "samples", "confusion"):
        if key not in run["recognition"]:
            raise InputError(f"{path}: its recognition has no {key!r}")
    for row in run["learning_sessions"]:
        for key in ("session", "basic_learned", "basic_types", "partial", "extra"):
            if key not in row:
                raise InputError(f"{path}: a learning session has no {key!r}")


def summarize(runs: list[dict], *, names=None) -> dict:
    """Return the figures over `runs` (the results of `load_runs`, or of `run_experiment`).

    `names`: what to call each run in errors (default its position).

    Raises
    ------
    InputError
        If there are no runs, a seed comes twice, or the runs' protocols differ in more than
        their seed and workers (the message names the settings and their values).
    """
    if not runs:
        raise InputError("no runs to summarise")
    names = list(names) if names is not None else [f"run {i + 1}" for i in range(len(runs))]
    seeds = [r["protocol"]["seed"] for r in runs]
    for seed in set(seeds):
        if seeds.count(seed) > 1:
            twice = [n for n, s in zip(names, seeds, strict=True) if s == seed]
            raise InputError(f"seed {seed} comes more than once: {', '.join(map(str, twice))}")
    # a setting an older version did not write is compared among the runs that have it
    protocols = [{k: v for k, v in r["protocol"].items() if k not in FREE} for r in runs]
    first: dict = {}
    where: dict = {}
    for name, protocol in zip(names, protocols, strict=True):
        for k, v in protocol.items():
            if k not in first:
                first[k], where[k] = v, name
            elif first[k] != v:
                differ = sorted(k for k in protocol if k in first and first[k] != protocol[k])
                shown = "; ".join(f"{k}: {first[k]!r} in {where[k]}, {protocol[k]!r} in {name}"
                                  for k in differ)
                raise InputError(f"the runs are not of one protocol: {shown}")
    unwritten = sorted(k for k in first if any(k not in p for p in protocols))
    order = np.argsort(seeds, kind="stable")
    runs = [runs[i] for i in order]
    rows = [_row(r) for r in runs]
    # a seed whose evaluation scored no step (nothing learned) has no accuracy: left out of the
    # mean, and counted
    accuracy = [r["accuracy"] for r in rows if r["accuracy"] is not None]
    sessions = sum(len(r["learning_sessions"]) for r in runs)
    pooled = Recognition()
    for r in runs:
        pooled.merge(Recognition.from_dict(r["recognition"]))
    over = [r.get("partial_over_full") or {} for r in runs]
    contested = sum(p.get("contested_steps", 0) for p in over)
    out = {
        "protocol": first,
        "unwritten": unwritten,
        "seeds": [r["seed"] for r in rows],
        "runs": rows,
        "recognition": {
            "seeds_scored": len(accuracy),
            "mean": float(np.mean(accuracy)) if accuracy else None,
            "sd": float(np.std(accuracy, ddof=1)) if len(accuracy) > 1 else None,
            "ci95": _interval(accuracy),
            "min": min(accuracy, default=None), "max": max(accuracy, default=None),
            "pooled": pooled.accuracy,
            "samples": pooled.samples,
            "confusion": pooled.as_dict()["confusion"],
        },
        "learning_sessions": sessions,
        "all_four": sum(r["all_four"] for r in rows),
        "partial_per_session": sum(r["partial"] for r in rows) / sessions if sessions else None,
        "extra_per_session": sum(r["extra"] for r in rows) / sessions if sessions else None,
        "partial_over_full": {
            "contested_steps": contested,
            "recognised_share": (sum(p.get("steps", 0) for p in over) / contested
                                 if contested else None),
            "higher_share": (sum(p.get("higher_steps", 0) for p in over) / contested
                             if contested else None),
        },
        "wall_seconds": {"min": min(r["wall_seconds"] for r in rows),
                         "max": max(r["wall_seconds"] for r in rows),
                         "mean": float(np.mean([r["wall_seconds"] for r in rows]))},
        "paper": runs[0].get("paper"),
    }
    return out


def _row(run: dict) -> dict:
    """Return one seed's figures."""
    ls = run["learning_sessions"]
    per_block = run["recognition"].get("per_block") or {}
    return {
        "seed": run["protocol"]["seed"],
        "accuracy": run["recognition"]["accuracy"],
        "samples": run["recognition"]["samples"],
        "per_block": {int(k): v for k, v in per_block.items()},
        "all_four": sum(s["basic_learned"] == len(TYPES) for s in ls),
        "sessions": len(ls),
        "missing": {s["session"]: sorted(set(TYPES) - set(s["basic_types"])) for s in ls
                    if s["basic_learned"] < len(TYPES)},
        "partial": sum(s["partial"] for s in ls),
        "extra": sum(s["extra"] for s in ls),
        "wall_seconds": run["wall_seconds"],
    }


def _interval(values) -> list[float] | None:
    """Return the 95 % confidence interval of the mean of `values` (Student's t); None for one."""
    n = len(values)
    if n < 2:
        return None
    mean, sd = float(np.mean(values)), float(np.std(values, ddof=1))
    half = float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return [mean - half, mean + half]


def format_summary(summary: dict) -> str:
    """Return the summary as text: a row a seed, then the figures over seeds and the targets."""
    blocks = sorted({b for r in summary["runs"] for b in r["per_block"]})
    p = summary["protocol"]
    lines = [f"smcl summary: {len(summary['runs'])} seeds of {p.get('sessions')} sessions of "
             f"{p.get('minutes'):g} simulated minutes"
             + (f", learning for {p['learn_minutes']:g}"
                if p.get("learn_minutes") not in (None, p.get("minutes")) else "")
             + (f", the first learning session for {p['first_learn_minutes']:g}"
                if p.get("first_learn_minutes") not in (None, p.get("learn_minutes")) else ""),
             "",
             "seed  recognition  " + "".join(f"{'block ' + str(b):>9}" for b in blocks)
             + "  all four  partial  extra   wall  learning sessions without all four"]
    for r in summary["runs"]:
        missing = "; ".join(f"{s}: {', '.join(t)}" for s, t in r["missing"].items()) or "-"
        lines.append(
            f"{r['seed']:4d}  {_percent(r['accuracy'], 2):>12}"
            + "".join(f"{_percent(r['per_block'].get(b)):>9}" for b in blocks)
            + f"  {r['all_four']:>4} of {r['sessions']}  {r['partial']:7d}  {r['extra']:5d}"
            f"  {r['wall_seconds']:4.0f} s  {missing}")
    rec = summary["recognition"]
    ci = rec["ci95"]
    paper = summary.get("paper") or {}
    n_sessions = summary["learning_sessions"]
    pof = summary["partial_over_full"]
    wall = summary["wall_seconds"]
    unscored = len(summary["runs"]) - rec["seeds_scored"]
    lines += [
        "",
        f"recognition, mean over seeds  {_percent(rec['mean'], 2)}"
        + (f"  (95 % CI {100 * ci[0]:.2f} to {100 * ci[1]:.2f} %, sd {100 * rec['sd']:.2f})"
           if ci else "")
        + (f"  min {100 * rec['min']:.2f} %, max {100 * rec['max']:.2f} %"
           if rec["mean"] is not None else "")
        + (f"  ({unscored} seed{'s' * (unscored > 1)} with no scored step left out)"
           if unscored else ""),
        f"recognition, pooled           {_percent(rec['pooled'], 2)} of {rec['samples']} steps",
        f"all four basic concepts       {summary['all_four']} of {n_sessions} learning sessions",
        f"partial per learning session  {summary['partial_per_session']:.2f}",
        f"extra per learning session    {summary['extra_per_session']:.2f}",
    ]
    if pof["contested_steps"]:
        lines.append(f"partial over its full one     recognised in "
                     f"{_percent(pof['recognised_share'])}, more active in "
                     f"{_percent(pof['higher_share'])} of {pof['contested_steps']} contested "
                     "steps")
    if summary.get("unwritten"):
        lines.append(f"settings some runs do not record (an older version): "
                     f"{', '.join(summary['unwritten'])}")
    lines += [f"wall time a seed              {_duration(wall['min'])} to "
              f"{_duration(wall['max'])} (mean {_duration(wall['mean'])})", ""]
    if paper and rec["mean"] is not None:
        lines += [
            "target                                   paper       here   met",
            _target("recognition at least the paper's", f"{100 * paper['accuracy']:.1f} %",
                    _percent(rec["mean"]), rec["mean"] >= paper["accuracy"],
                    None if ci is None else ci[0] >= paper["accuracy"]),
            _target("recognition at least 95 %", "", _percent(rec["mean"]),
                    rec["mean"] >= TARGET_ACCURACY,
                    None if ci is None else ci[0] >= TARGET_ACCURACY),
            _target("all four basics in every session", "5 of 5",
                    f"{summary['all_four']} of {n_sessions}",
                    summary["all_four"] == n_sessions, None),
            _target("at most 0.5 partial a session", f"{paper['partial_per_session']:.1f}",
                    f"{summary['partial_per_session']:.2f}",
                    summary["partial_per_session"] <= TARGET_PARTIAL, None),
        ]
    return "\n".join(lines)


def _target(name: str, paper: str, here: str, met: bool, surely: bool | None) -> str:
    verdict = "yes" if met else "no"
    if met and surely is not None:
        verdict += " (the CI's lower end too)" if surely else " (not the CI's lower end)"
    return f"{name:38s} {paper:>7s} {here:>10s}   {verdict}"


def _percent(x: float | None, digits: int = 1) -> str:
    return "-" if x is None else f"{100 * x:.{digits}f} %"


def _duration(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m} min {s} s" if m else f"{s} s"


def write_json(summary: dict, path) -> None:
    """Write `summary` as JSON (block numbers become strings, as JSON keys must)."""
    Path(path).write_text(json.dumps(summary, indent=2) + "\n")


def compare(summary: dict, baseline: dict) -> dict:
    """Return the paired comparison of two summaries (`summarize`) over their common seeds.

    Per seed the change in recognition; over the seeds scored in both, the mean change with its
    95 % confidence interval (a paired Student's t) and on how many seeds it is higher, lower or
    the same; the learning figures of both over the common seeds; and the protocol settings in
    which the two differ.

    Raises
    ------
    InputError
        If the two have no seed in common.
    """
    ours = {r["seed"]: r for r in summary["runs"]}
    theirs = {r["seed"]: r for r in baseline["runs"]}
    common = sorted(ours.keys() & theirs.keys())
    if not common:
        raise InputError(f"no seed in common: {sorted(ours)} against {sorted(theirs)}")
    rows = []
    for seed in common:
        a, b = ours[seed]["accuracy"], theirs[seed]["accuracy"]
        rows.append({"seed": seed, "accuracy": a, "against": b,
                     "change": a - b if a is not None and b is not None else None,
                     "all_four": ours[seed]["all_four"],
                     "all_four_against": theirs[seed]["all_four"],
                     "partial": ours[seed]["partial"],
                     "partial_against": theirs[seed]["partial"]})
    changes = [r["change"] for r in rows if r["change"] is not None]
    # a setting one side's runs do not record (an older version) is not a difference
    keys = summary["protocol"].keys() & baseline["protocol"].keys()
    sessions = sum(ours[s]["sessions"] for s in common)
    return {
        "seeds": common,
        "only_here": sorted(ours.keys() - theirs.keys()),
        "only_against": sorted(theirs.keys() - ours.keys()),
        "differ": {k: [summary["protocol"].get(k), baseline["protocol"].get(k)]
                   for k in sorted(keys)
                   if summary["protocol"].get(k) != baseline["protocol"].get(k)},
        # settings only one side records: what the other side ran is not known
        "one_sided": {k: [summary["protocol"].get(k), baseline["protocol"].get(k)]
                      for k in sorted(summary["protocol"].keys() ^ baseline["protocol"].keys())},
        "rows": rows,
        "change": {"mean": float(np.mean(changes)) if changes else None,
                   "ci95": _interval(changes),
                   "higher": sum(c > 0 for c in changes), "lower": sum(c < 0 for c in changes),
                   "same": sum(c == 0 for c in changes)},
        "mean": float(np.mean([r["accuracy"] for r in rows if r["change"] is not None]))
        if changes else None,
        "mean_against": float(np.mean([r["against"] for r in rows if r["change"] is not None]))
        if changes else None,
        "learning_sessions": sessions,
        "all_four": [sum(r["all_four"] for r in rows), sum(r["all_four_against"] for r in rows)],
        "partial_per_session": [sum(r["partial"] for r in rows) / sessions,
                                sum(r["partial_against"] for r in rows) / sessions],
    }


def format_comparison(comparison: dict) -> str:
    """Return the comparison as text: a row a common seed, then the mean change."""
    c = comparison
    differ = "; ".join(f"{k}: {here!r} against {there!r}"
                       for k, (here, there) in c["differ"].items()) or "none"
    one_sided = "; ".join(f"{k}: {here!r} here" if there is None else f"{k}: {there!r} there"
                          for k, (here, there) in c.get("one_sided", {}).items())
    lines = ["", f"against the baseline runs (settings that differ: {differ})"
             + (f"; recorded by one side only: {one_sided}" if one_sided else ""), "",
             "seed  recognition      against     change  all four, against  partial, against"]
    for r in c["rows"]:
        change = "-" if r["change"] is None else f"{100 * r['change']:+.2f}"
        lines.append(f"{r['seed']:4d}  {_percent(r['accuracy'], 2):>11}  "
                     f"{_percent(r['against'], 2):>11}  {change:>9}  "
                     f"{r['all_four']:>8} / {r['all_four_against']:<8}  "
                     f"{r['partial']:>7} / {r['partial_against']}")
    ch = c["change"]
    if ch["mean"] is not None:
        ci = ch["ci95"]
        lines += ["", f"recognition {_percent(c['mean'], 2)} against "
                  f"{_percent(c['mean_against'], 2)} over {len(c['seeds'])} seeds: "
                  f"{100 * ch['mean']:+.2f} points"
                  + (f" (95 % CI {100 * ci[0]:+.2f} to {100 * ci[1]:+.2f}, paired)" if ci else "")
                  + f", higher on {ch['higher']}, lower on {ch['lower']}, the same on "
                  f"{ch['same']}"]
    n = c["learning_sessions"]
    lines += [f"all four basics in {c['all_four'][0]} of {n} learning sessions against "
              f"{c['all_four'][1]}; partial a session {c['partial_per_session'][0]:.2f} against "
              f"{c['partial_per_session'][1]:.2f}"]
    for key, name in (("only_here", "only in these runs"),
                      ("only_against", "only in the baseline")):
        if c[key]:
            lines.append(f"seeds {name}, left out: {', '.join(map(str, c[key]))}")
    return "\n".join(lines)


def add_arguments(parser) -> None:
    """Add the ``smcl summary`` flags to `parser`."""
    parser.add_argument("runs", nargs="+", metavar="RUN.json",
                        help="the --json files of smcl experiment runs of one protocol, one a "
                             "seed")
    parser.add_argument("--against", nargs="+", metavar="RUN.json", default=None,
                        help="baseline runs (one protocol, which may differ from the runs'): "
                             "also compare the two seed by seed")
    parser.add_argument("--json", metavar="PATH", default=None,
                        help="also write the summary (and the comparison) to PATH as JSON")


def main(args) -> int:
    """Run ``smcl summary``."""
    runs = load_runs(args.runs)
    summary = summarize(runs, names=args.runs)
    comparison = None
    if args.against:
        baseline = summarize(load_runs(args.against), names=args.against)
        comparison = compare(summary, baseline)
    print(format_summary(summary))
    if comparison is not None:
        print(format_comparison(comparison))
        summary = {**summary, "against": comparison}
    if args.json:
        write_json(summary, args.json)
        print(f"\nwrote {args.json}")
    return 0
