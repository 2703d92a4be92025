"""The ``smcl`` command line.

``smcl run`` runs one learning session in the e-puck world and logs it to rerun; ``smcl learn``
runs the learner over a recorded sensorimotor stream (npz or CSV, from the simulator or a real
robot); ``smcl experiment`` runs the paper's protocol; ``smcl summary`` gives the figures over
several seeds' runs of it; ``smcl view`` opens a saved recording;
``smcl version`` prints the version. ``smcl run`` follows rerun's
example skeleton (``rr.script_add_args`` / ``rr.script_setup`` / ``rr.script_teardown``), with two
changes that this machine needs: ``--serve`` binds the web viewer to 127.0.0.1 (rerun's own
``--serve`` binds every interface), and with no sink flag and no display the session is saved to
``recordings/`` instead of spawning a viewer that cannot open.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

APP_ID = "smcl"
RECORDINGS = Path("recordings")


class RunError(Exception):
    """A ``smcl run`` request that cannot be carried out; the message says why."""


class EventTally:
    """Observer counting steps, simulated time and learner events, for the summary.

    Parameters
    ----------
    progress_every : float or None
        Print a progress line every this many simulated seconds (None: never).
    """

    def __init__(self, *, progress_every: float | None = 60.0) -> None:
        self.steps = 0
        self.sim_seconds = 0.0
        self.events: Counter[str] = Counter()
        self.progress_every = progress_every
        self._next_progress = progress_every

    def on_reset(self, session: Any) -> None:
        """Start counting afresh."""
        self.steps, self.sim_seconds, self.events = 0, 0.0, Counter()
        self._next_progress = self.progress_every

    def on_events(self, session: Any, events: list) -> None:
        """Count learner events that came between steps (`app.session.Session.notify`)."""
        self.events.update(type(e).__name__ for e in events)

    def on_step(self, session: Any, record: Any, events: list) -> None:
        """Count one step and its events."""
        self.steps += 1
        hz = getattr(getattr(session, "config", None), "control_hz", None)
        self.sim_seconds = self.steps / hz if hz else float(record.sim_time)
        if events:
            self.events.update(type(e).__name__ for e in events)
        if self._next_progress is not None and self.sim_seconds >= self._next_progress:
            self._next_progress += self.progress_every
            learner = getattr(session, "learner", None)
            sizes = ""
            if learner is not None:
                sizes = (f", W {len(learner.working_memory)} SM {len(learner.short_term)} "
                         f"LM {len(learner.long_term)}")
            changes = sum(v for k, v in self.events.items() if k.startswith("ChangePoint"))
            print(f"  {self.sim_seconds / 60:5.1f} min: {self.steps} steps, {changes} change "
                  f"points{sizes}", flush=True)

    def on_close(self, session: Any) -> None:
        """Nothing to release."""


def _parser() -> argparse.ArgumentParser:
    import rerun as rr

    parser = argparse.ArgumentParser(prog="smcl", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("version", help="print the version")

    run = sub.add_parser(
        "run", help="run one learning session and log it to rerun",
        description="Run one learning session in the e-puck world and log it to rerun. With no "
                    "sink flag: the native viewer where a display exists, otherwise a file in "
                    "recordings/.")
    rr.script_add_args(run)
    run.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                     help="address --serve listens on (default 127.0.0.1, this machine only)")
    run.add_argument("--seed", type=int, default=0, help="seed of the world and behaviors")
    run.add_argument("--minutes", type=float, default=10.0,
                     help="simulated minutes to run (default 10)")
    run.add_argument("--speed", type=float, default=None, metavar="X",
                     help="run at most X times real time (1: watch it live); default: as fast "
                          "as possible")
    run.add_argument("--no-learn", action="store_true",
                     help="run the world and the fixed behaviors only, without the learner")
    run.add_argument("--concepts", metavar="FILE", default=None,
                     help="start from the long-term memory saved in FILE")
    run.add_argument("--concepts-out", metavar="FILE", default=None,
                     help="save the long-term memory to FILE at the end (also when interrupted)")
    _add_consolidate(run, "at the end")
    _add_split(run)
    run.add_argument("--record-stream", metavar="PATH", default=None,
                     help="write the sensorimotor stream to PATH (.npz or .csv) and its ground "
                          "truth beside it (PATH's stem + .truth + suffix)")
    run.add_argument("--json", metavar="PATH", default=None,
                     help="write a summary (seed, steps, sim_seconds, change points, memory "
                          "sizes, concepts) to PATH")

    learn = sub.add_parser(
        "learn", help="run the concept learner over a recorded sensorimotor stream",
        description="Run the concept learner over a recorded stream (.npz or .csv). Sensors and "
                    "motors are told apart by the column names (s0.., m0..) or by --sensors and "
                    "--motors.")
    learn.add_argument("stream", help="the stream file (.npz or .csv)")
    learn.add_argument("--sensors", metavar="COLS", default=None,
                       help="sensor columns: names or 0-based indices, commas, ranges a-b")
    learn.add_argument("--motors", metavar="COLS", default=None,
                       help="motor columns, as --sensors")
    learn.add_argument("--l-min", type=int, default=None, metavar="N",
                       help="shortest concept in samples (default: the paper's 120)")
    learn.add_argument("--hz", type=float, default=None,
                       help="samples per second (default: the file's, else 20)")
    learn.add_argument("--concepts", metavar="FILE", default=None,
                       help="start from the long-term memory saved in FILE")
    learn.add_argument("--concepts-out", metavar="FILE", default=None,
                       help="save the learned long-term memory to FILE (also when interrupted)")
    learn.add_argument("--save", metavar="FILE.rrd", default=None,
                       help="write a rerun recording of the signals, change scores, memories "
                            "and events")
    _add_consolidate(learn, "at the stream's end")
    _add_split(learn)
    learn.add_argument("--json", metavar="PATH", default=None, help="write a summary to PATH")
    learn.add_argument("--quiet", action="store_true", help="no progress lines")

    from app.experiment import add_arguments

    experiment = sub.add_parser(
        "experiment", help="run the paper's 50-session experiment",
        description="The paper's protocol: learn in one session of ten, recognise in the others, "
                    "and print the table beside the paper's figures.")
    add_arguments(experiment)

    from app.summary import add_arguments as add_summary_arguments
    summary = sub.add_parser(
        "summary", help="figures over several seeds' smcl experiment --json files",
        description="Read the --json files of smcl experiment runs that differ only in their "
                    "seed; print one row a seed, the mean recognition with its 95 % confidence "
                    "interval over seeds, and the paper's and the issue's targets.")
    add_summary_arguments(summary)
    view = sub.add_parser(
        "view", help="open a saved .rrd recording",
        description="Open a saved recording: the native viewer where a display exists, "
                    "otherwise a web viewer on 127.0.0.1 (its URL is printed).")
    view.add_argument("file", help="the .rrd recording")
    view.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                      help="address the web viewer listens on (default 127.0.0.1)")
    view.add_argument("--web", action="store_true",
                      help="use the web viewer even where a display exists")
    view.add_argument("--screenshot", metavar="PNG", default=None,
                      help="load the recording in headless Chromium, save a screenshot of the "
                           "web viewer to PNG, and exit")
    return parser


def _parse(argv: list[str] | None) -> argparse.Namespace:
    """Parse `argv`; refuse a single-value option given ``--`` as its value.

    argparse strips a ``--`` value (``--minutes=--``) and stores ``[]`` without calling the
    option's type, so a float option would arrive as a list; it is refused as argparse refuses
    any other unparsable value (usage, exit 2).
    """
    parser = _parser()
    args = parser.parse_args(argv)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    command = sub.choices[args.command]
    for action in command._actions:
        if (action.nargs is None and action.type is not None
                and isinstance(getattr(args, action.dest, None), list)):
            kind = getattr(action.type, "__name__", repr(action.type))  # argparse's wording
            command.error(f"argument {'/'.join(action.option_strings)}: invalid {kind} value: "
                          "'--'")
    return args


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``smcl`` console script."""
    args = _parse(argv)
    if args.command == "version":
        import smcl

        print(smcl.__version__)
        return 0
    from smcl.errors import SmclError

    commands = {"run": run, "learn": learn, "experiment": experiment, "summary": summary,
                "view": view}
    try:
        return commands[args.command](args)
    except (RunError, SmclError) as exc:
        # SmclError: a configuration or file the learner, world or readers refused, with its
        # own explanation; before any work is done, so nothing is lost
        print(f"smcl {args.command}: error: {exc}", file=sys.stderr)
        return 2


# ---------------------------------------------------------------------------------------------
# smcl run


class _Requested:
    """Which signal asked a run to stop (None: none yet), for `_interruptible`'s callers."""

    def __init__(self) -> None:
        self.signal: str | None = None

    def __call__(self) -> str | None:
        return self.signal


@contextlib.contextmanager
def _interruptible() -> Iterator[_Requested]:
    """Turn SIGINT and SIGTERM into KeyboardInterrupt, so that a run always ends cleanly.

    SIGINT is set too because a process started in the background by a non-interactive shell
    inherits it ignored, and Python then never raises KeyboardInterrupt for it. The signal is
    also recorded in the object yielded: Python swallows an exception raised where it cannot
    propagate (an at-fork hook, as a process pool forks its workers, prints "Exception
    ignored"), and a caller that checks the record between units of work stops anyway.
    """
    requested = _Requested()

    def _raise(signum: int, frame: Any) -> None:
        requested.signal = signal.Signals(signum).name
        raise KeyboardInterrupt(requested.signal)

    held = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, _raise) for s in held}
    try:
        yield requested
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


class Pace:
    """Observer that holds a session to at most `speed` times real time (to watch it live).

    Parameters
    ----------
    speed : float
        Simulated seconds per wall-clock second.
    """

    def __init__(self, speed: float) -> None:
        self.speed = speed
        self._start = time.monotonic()

    def on_reset(self, session: Any) -> None:
        """Start the clock."""
        self._start = time.monotonic()

    def on_step(self, session: Any, record: Any, events: list) -> None:
        """Sleep until the wall clock has caught up with the simulation."""
        ahead = self._start + record.sim_time / self.speed - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)

    def on_close(self, session: Any) -> None:
        """Nothing to release."""


class StopAtStep:
    """Observer that ends a run cleanly at a step boundary after SIGINT or SIGTERM.

    The first signal only asks: the run stops once every observer has seen the current step,
    so that the recording and the summary agree on the steps taken. A second signal stops at
    once (KeyboardInterrupt wherever the program is).
    """

    def __init__(self) -> None:
        self.requested: str | None = None

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested is not None:
            raise KeyboardInterrupt(signal.Signals(signum).name)
        self.requested = signal.Signals(signum).name

    @contextlib.contextmanager
    def installed(self) -> Iterator[None]:
        """Handle SIGINT and SIGTERM this way while the block runs."""
        previous = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)

    def on_reset(self, session: Any) -> None:
        """Nothing to do."""

    def on_step(self, session: Any, record: Any, events: list) -> None:
        """Stop here if a signal asked for it."""
        if self.requested is not None:
            raise KeyboardInterrupt(self.requested)

    def on_close(self, session: Any) -> None:
        """Nothing to do."""


@contextlib.contextmanager
def _uninterrupted() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while the recording is finished (its footer written)."""
    held = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)


def default_recording_path(seed: int) -> Path:
    """Return ``recordings/session-seed<seed>-<date>-<time>.rrd``."""
    return RECORDINGS / f"session-seed{seed}-{time.strftime('%Y%m%d-%H%M%S')}.rrd"


def _open_sink(args: argparse.Namespace, blueprint: Any) -> tuple[Any, Any, str]:
    """Set up the recording as the flags ask; return (recording, web viewer, description)."""
    import rerun as rr

    from app.viewer import WebViewer, has_display

    if args.headless:
        return None, None, "headless: nothing recorded"
    sinks = [args.serve, args.connect, args.save is not None, args.stdout]
    if sum(map(bool, sinks)) > 1:
        raise RunError("give at most one of --serve, --connect, --save, --stdout")
    viewer = None
    setup = argparse.Namespace(**vars(args))
    if args.serve:
        viewer = WebViewer(bind=args.bind).start()
        setup.serve, setup.connect, setup.url = False, True, viewer.grpc_url
        where = f"web viewer: {viewer.url}"
    elif args.connect:
        url = args.url or DEFAULT_VIEWER_URL
        if not _listening(url):
            raise RunError(f"--connect: no viewer is listening at {url}; start one (rerun), "
                           "or use --serve for a web viewer or --save FILE.rrd")
        where = f"viewer at {url}"
    elif args.stdout:
        # Everything else that writes to fd 1 (our messages, pybullet's C code) would corrupt
        # the stream: the recording gets a duplicate of fd 1, and fd 1 becomes stderr.
        real_stdout = os.dup(1)
        sys.stdout.flush()
        os.dup2(2, 1)
        setup.stdout, setup.save = False, f"/dev/fd/{real_stdout}"
        where = "stdout"
    else:
        if args.save is None and not has_display():
            setup.save = str(default_recording_path(args.seed))
        if setup.save is not None:
            Path(setup.save).parent.mkdir(parents=True, exist_ok=True)
            where = f"file {setup.save}"
        else:
            where = "native viewer"
    rec = rr.script_setup(setup, APP_ID, default_blueprint=blueprint)
    if not args.stdout:
        args.save = setup.save
    return rec, viewer, where


DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"  # rerun's own default for --connect


def _listening(url: str, timeout: float = 1.0) -> bool:
    """Whether something accepts TCP connections at the host and port of a viewer URL."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(url.replace("rerun+", "", 1))
    if parts.hostname is None:
        raise RunError(f"--url {url}: expected an address like {DEFAULT_VIEWER_URL}")
    try:
        port = parts.port or (443 if parts.scheme == "https" else 80)
    except ValueError as exc:
        raise RunError(f"--url {url}: {exc}") from None
    try:
        with socket.create_connection((parts.hostname, port), timeout=timeout):
            return True
    except OSError:
        return False


def _make_learner(args: argparse.Namespace) -> Any:
    if args.no_learn:
        for flag in ("concepts", "concepts_out", "consolidate", "split"):
            if getattr(args, flag, None):
                raise RunError(f"--{flag.replace('_', '-')} needs the learner; drop --no-learn")
        return None
    try:
        from smcl.learner import ConceptLearner
    except ImportError as exc:
        if args.concepts:
            raise RunError("--concepts needs the concept learner (smcl.learner), which is not "
                           "in this version yet") from exc
        return None
    from smcl import LearnerConfig

    learner = ConceptLearner(LearnerConfig(split=args.split))
    if args.concepts:
        _load_long_term(learner, args.concepts)
    return learner


def _load_long_term(learner: Any, path: str) -> None:
    try:
        from smcl.persistence import load_concepts
    except ImportError as exc:
        raise RunError("--concepts needs concept persistence (smcl.persistence), which is not "
                       "in this version yet") from exc
    if not Path(path).is_file():
        raise RunError(f"--concepts {path}: no such file")
    config = getattr(learner, "config", None)
    try:
        concepts, _ = load_concepts(path, n_sensors=getattr(config, "n_sensors", None),
                                    n_motors=getattr(config, "n_motors", None))
    except ValueError as exc:
        raise RunError(f"--concepts {path}: {exc}") from exc
    load = getattr(learner, "load_long_term", None)
    if not callable(load):
        raise RunError(f"read {len(concepts)} concepts from {path}, but this learner cannot "
                       "start from saved concepts yet (ConceptLearner has no load_long_term)")
    try:
        load(concepts)
    except ValueError as exc:
        raise RunError(f"--concepts {path}: {exc}") from exc
    print(f"loaded {len(concepts)} concepts into long-term memory from {path}", file=sys.stderr,
          flush=True)


def _add_consolidate(parser: argparse.ArgumentParser, when: str) -> None:
    """Give `parser` the ``--consolidate N`` flag of ``smcl run`` and ``smcl learn``."""
    parser.add_argument("--consolidate", type=int, default=0, metavar="N",
                        help=f"{when}, short-term concepts with at least N instances move to "
                             "long-term memory (default 0: none, the paper's; smcl experiment "
                             "consolidates at 2)")


def _add_split(parser: argparse.ArgumentParser) -> None:
    """Give `parser` the ``--split/--no-split`` flag of ``smcl run`` and ``smcl learn``."""
    parser.add_argument("--split", action=argparse.BooleanOptionalAction, default=False,
                        help="a concept whose exemplars move on a sensor it lacks in some and "
                             "stay still there in others splits in two (smcl.split; default "
                             "off, the paper's; smcl experiment splits by default)")


def _check_consolidate(args: argparse.Namespace) -> None:
    """Refuse a negative ``--consolidate`` before anything runs."""
    if args.consolidate < 0:
        raise RunError(f"--consolidate must be an integer >= 0 (0: none), got {args.consolidate}")


def _check_output(path: str | None, flag: str, suffixes: tuple[str, ...] = (), *,
                  directory: bool = False) -> None:
    """Refuse an output path that cannot be written, before any work is done.

    `directory`: the flag names a directory to write files in (created if missing), not a file.
    The nearest existing folder is probed by creating and removing a file in it, so that a
    read-only or special file system (``/proc``) is refused here, also for root.
    """
    if path is None:
        return
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise RunError(f"{flag} {path}: expected a {' or '.join(suffixes)} file")
    if directory:
        if p.exists() and not p.is_dir():
            raise RunError(f"{flag} {path}: is a file, not a directory")
    elif p.is_dir():
        raise RunError(f"{flag} {path}: is a directory")
    parent = p if directory else p.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise RunError(f"{flag} {path}: {parent} is not a directory")
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise RunError(f"{flag} {path}: cannot write in {parent} "
                       f"({exc.strerror or exc})") from None


def _write_json(path: str, data: Any, flag: str = "--json") -> None:
    """Write `data` as JSON to `path`; a failure is a `RunError` naming the flag."""
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(data, indent=2) + "\n")
    except OSError as exc:
        raise RunError(f"{flag} {path}: could not write ({exc.strerror or exc})") from None


def save_long_term(learner: Any, path: str, *, extra: dict) -> str:
    """Save the learner's long-term memory to `path`; return a sentence saying what was kept."""
    from smcl.persistence import save_concepts

    concepts = list(learner.long_term)
    save_concepts(path, concepts, config=learner.config, extra=extra)
    pending = len(learner.short_term)
    note = (f" ({pending} short-term concept{'s' if pending != 1 else ''} not yet confirmed "
            "are not kept)" if pending else "")
    return f"saved {len(concepts)} long-term concepts to {path}{note}"


def concepts_summary(learner: Any) -> tuple[dict, list]:
    """Return the sizes of W, SM and LM and a JSON-ready description of every concept."""
    memories, concepts = {}, []
    for name in ("working_memory", "short_term", "long_term"):
        items = list(getattr(learner, name, ()) or ()) if learner is not None else []
        memories[name] = len(items)
        if name == "working_memory":
            continue
        for c in items:
            concepts.append({
                "id": int(c.id), "memory": name, "n": int(c.n), "mu": float(c.mu),
                "sigma": float(c.sigma), "dims": [int(d) for d in c.dims],
                "length": int(len(c.center)), "kind": str(getattr(c, "kind", "")),
            })
    return memories, concepts


def summarize(args: argparse.Namespace, session: Any, tally: EventTally, *,
              interrupted: bool, wall_seconds: float, where: str,
              result: dict | None = None) -> dict:
    """Return the run's summary: seed, steps, sim_seconds, change points, memories, concepts."""
    learner = getattr(session, "learner", None)
    memories, concepts = concepts_summary(learner)
    change_points = sum(v for k, v in tally.events.items() if k.startswith("ChangePoint"))
    config = getattr(session, "config", None)
    dt = getattr(config, "control_dt", None)
    sim_seconds = tally.steps * dt if dt else tally.sim_seconds
    result = result or {}
    return {
        "seed": args.seed,
        "steps": tally.steps,
        "sim_seconds": round(sim_seconds, 6),
        "wall_seconds": round(wall_seconds, 3),
        "real_time_factor": round(tally.sim_seconds / wall_seconds, 3) if wall_seconds else None,
        "learning": learner is not None,
        "change_points": change_points,
        "events": dict(sorted(tally.events.items())),
        "working_memory": memories["working_memory"],
        "short_term": memories["short_term"],
        "long_term": memories["long_term"],
        "concepts": concepts,
        "interrupted": interrupted,
        "recording": args.save if args.save else where,
        "winners": result.get("winners"),
        "stats": result.get("stats"),
        "concepts_out": getattr(args, "concepts_out", None),
        "stream": getattr(args, "record_stream", None),
    }


def run(args: argparse.Namespace) -> int:
    """Run ``smcl run``: one session, logged where the flags say."""
    if not (math.isfinite(args.minutes) and args.minutes > 0):
        raise RunError(f"--minutes must be positive and finite, got {args.minutes}")
    if args.speed is not None and not (math.isfinite(args.speed) and args.speed > 0):
        raise RunError(f"--speed must be positive and finite, got {args.speed}")
    if args.seed < 0:
        raise RunError(f"--seed must be a non-negative integer, got {args.seed}")
    _check_consolidate(args)
    _check_output(args.concepts_out, "--concepts-out")
    _check_output(args.record_stream, "--record-stream", (".npz", ".csv"))
    _check_output(args.json, "--json")
    _check_output(args.save, "--save", (".rrd",))
    try:
        import app.session  # noqa: F401
    except ImportError as exc:
        raise RunError(f"the session loop (app.session) is not available: {exc}") from exc
    from app.blueprint import default_blueprint

    learner = _make_learner(args)
    rec, viewer, where = _open_sink(args, default_blueprint())
    try:
        return _run_session(args, learner, rec, viewer, where)
    finally:
        if viewer is not None:
            viewer.stop()


def _run_session(args: argparse.Namespace, learner: Any, rec: Any, viewer: Any,
                 where: str) -> int:
    import rerun as rr

    from app.recording import FILE_FLUSH_SECONDS, FLUSH_SECONDS, Recorder
    from app.session import Session
    from app.viewer import wait_forever

    tally = EventTally()
    stop = StopAtStep()
    live = not (args.save or args.stdout)
    observers: list[Any] = [tally]
    if rec is not None:
        observers.append(Recorder(rec, flush_seconds=FLUSH_SECONDS if live else
                                  FILE_FLUSH_SECONDS))
    streams = None
    if args.record_stream:
        from app.streams import StreamRecorder

        streams = StreamRecorder(args.record_stream)
        observers.append(streams)
    if args.speed is not None:
        observers.append(Pace(args.speed))
    observers.append(stop)  # last: every other observer has seen the step it stops at
    print(f"smcl run: seed {args.seed}, {args.minutes:g} simulated minutes, "
          f"{'learning' if learner is not None else 'no learner'}; {where}", flush=True)
    interrupted = False
    started = time.perf_counter()
    session = None
    result = None
    kept: list[str] = []
    try:
        with stop.installed():
            try:
                session = Session(seed=args.seed, learner=learner, observers=observers)
                result = session.run(minutes=args.minutes)
                if args.consolidate and learner is not None:
                    session.notify(learner.consolidate(args.consolidate))
            except KeyboardInterrupt:
                interrupted = True
                print("interrupted: finishing the recording", file=sys.stderr, flush=True)
    finally:
        with _uninterrupted():
            if session is not None:
                session.close()
            if rec is not None:
                try:
                    rec.flush()
                    rec.disconnect()
                    kept.append(f"recording {args.save or where} closed")
                except RuntimeError as exc:  # a viewer that went away while we ran
                    print(f"smcl run: warning: the recording could not be delivered: {exc}",
                          file=sys.stderr, flush=True)
            kept.extend(_keep_outputs(args, learner, streams, session))
    if interrupted:
        print("interrupted; kept: " + ("; ".join(kept) if kept else "nothing (no output flag)"),
              file=sys.stderr, flush=True)
    wall = time.perf_counter() - started
    summary = summarize(args, session, tally, interrupted=interrupted, wall_seconds=wall,
                        where=where, result=result)
    if args.json:
        _write_json(args.json, summary)
    print(json.dumps({k: v for k, v in summary.items() if k not in ("concepts", "stats")}),
          flush=True)
    if args.save:
        print(f"saved {args.save}; open it with: smcl view {args.save}", flush=True)
    if viewer is not None and not interrupted:
        with _interruptible():
            wait_forever(f"serving {viewer.url} (Ctrl-C to stop)")
    rr.script_teardown(argparse.Namespace(serve=False))
    return 130 if interrupted else 0


def _keep_outputs(args: argparse.Namespace, learner: Any, streams: Any, session: Any
                  ) -> list[str]:
    """Write the stream and the concepts a run asked for; return what was written."""
    kept = []
    if streams is not None:
        written = streams.write()
        if written is None:
            kept.append("no stream (no step was taken)")
        else:
            kept.append(f"stream of {len(streams.sm)} samples in {written[0]} (truth in "
                        f"{written[1]})")
    if args.concepts_out and learner is not None:
        steps = getattr(session, "step_count", 0)
        kept.append(save_long_term(learner, args.concepts_out,
                                   extra={"seed": args.seed, "steps": steps}))
    for line in kept:
        print(line, file=sys.stderr, flush=True)
    return kept


# ---------------------------------------------------------------------------------------------
# smcl learn


@dataclass(frozen=True)
class StreamStep:
    """One sample of a recorded stream, shaped like `app.session.StepRecord` for observers."""

    step: int
    sim_time: float
    obs: Any
    action: Any
    sm: Any
    info: dict = field(default_factory=dict)
    winner: str | None = None
    activations: dict = field(default_factory=dict)


class StreamSession:
    """What observers (`app.recording.Recorder`, `EventTally`) see of a stream: no world.

    Parameters
    ----------
    learner : ConceptLearner
    hz : float
        Samples per second (the stream's simulated time runs at this rate).
    """

    world = None

    def __init__(self, learner: Any, hz: float) -> None:
        self.learner = learner
        self.config = argparse.Namespace(control_hz=hz, control_dt=1.0 / hz)


def learn(args: argparse.Namespace) -> int:
    """Run ``smcl learn``: the concept learner over a recorded stream."""
    from app.session import notify_observers
    from app.streams import read_stream
    from smcl import LearnerConfig
    from smcl.learner import ConceptLearner

    if args.hz is not None and not (math.isfinite(args.hz) and args.hz > 0):
        raise RunError(f"--hz must be a positive number, got {args.hz}")
    _check_consolidate(args)
    _check_output(args.concepts_out, "--concepts-out")
    _check_output(args.save, "--save", (".rrd",))
    _check_output(args.json, "--json")
    stream = read_stream(args.stream, sensors=args.sensors, motors=args.motors)
    if stream.n_sensors < 1 or stream.n_motors < 1:
        raise RunError(f"{args.stream}: the learner needs at least one sensor and one motor "
                       f"column, got {stream.n_sensors} sensors and {stream.n_motors} motors "
                       f"(columns {list(stream.columns)})")
    kwargs = {} if args.l_min is None else {"l_min": args.l_min}
    config = LearnerConfig(n_sensors=stream.n_sensors, n_motors=stream.n_motors,
                           split=args.split, **kwargs)
    if args.l_min is not None and config.window_length > len(stream):
        raise RunError(f"--l-min {args.l_min}: the window around a change point would be "
                       f"{config.window_length} samples (2 x 10 x l_min), longer than the "
                       f"stream's {len(stream)}; no concept could be found")
    learner = ConceptLearner(config)
    if args.concepts:
        _load_long_term(learner, args.concepts)
    hz = args.hz or stream.hz or 20.0
    session = StreamSession(learner, hz)
    tally = EventTally(progress_every=None if args.quiet else 600.0)
    stop = StopAtStep()
    observers: list[Any] = [tally]
    rec = None
    if args.save:
        import rerun as rr

        from app.blueprint import default_blueprint
        from app.recording import FILE_FLUSH_SECONDS, Recorder

        Path(args.save).parent.mkdir(parents=True, exist_ok=True)
        rec = rr.RecordingStream(APP_ID)
        rec.save(args.save, default_blueprint=default_blueprint())
        observers.append(Recorder(rec, flush_seconds=FILE_FLUSH_SECONDS))
    observers.append(stop)
    print(f"smcl learn: {len(stream)} samples of {stream.n_sensors} sensors + "
          f"{stream.n_motors} motors from {args.stream} at {hz:g} Hz"
          + (f" (skipped columns {list(stream.skipped)})" if stream.skipped else ""), flush=True)
    interrupted = False
    started = time.perf_counter()
    kept: list[str] = []
    n_s = stream.n_sensors
    try:
        with stop.installed():
            try:
                for o in observers:
                    o.on_reset(session)
                update = learner.update
                for i, x in enumerate(stream.X):
                    events = update(x)
                    record = StreamStep(i, i / hz, x[:n_s], x[n_s:], x)
                    for o in observers:
                        o.on_step(session, record, events)
                if args.consolidate:
                    notify_observers(observers, session, learner.consolidate(args.consolidate))
            except KeyboardInterrupt:
                interrupted = True
                print(f"interrupted at sample {learner.t} of {len(stream)}", file=sys.stderr,
                      flush=True)
    finally:
        with _uninterrupted():
            for o in observers:
                o.on_close(session)
            if rec is not None:
                rec.flush()
                rec.disconnect()
                kept.append(f"recording {args.save} closed")
                print(f"saved {args.save}; open it with: smcl view {args.save}", flush=True)
            if args.concepts_out:
                line = save_long_term(learner, args.concepts_out,
                                      extra={"stream": str(args.stream), "samples": learner.t})
                kept.append(line)
                print(line, file=sys.stderr, flush=True)
    if interrupted:
        print("interrupted; kept: " + ("; ".join(kept) if kept else
                                       "nothing (give --concepts-out to keep the concepts)"),
              file=sys.stderr, flush=True)
    memories, concepts = concepts_summary(learner)
    change_points = sum(v for k, v in tally.events.items() if k.startswith("ChangePoint"))
    summary = {
        "stream": str(args.stream),
        "samples": len(stream),
        "samples_seen": learner.t,
        "n_sensors": stream.n_sensors,
        "n_motors": stream.n_motors,
        "columns": list(stream.columns),
        "hz": hz,
        "l_min": config.l_min,
        "wall_seconds": round(time.perf_counter() - started, 3),
        "change_points": change_points,
        "events": dict(sorted(tally.events.items())),
        **memories,
        "concepts": concepts,
        "stats": dict(learner.stats),
        "interrupted": interrupted,
        "recording": args.save,
        "concepts_out": args.concepts_out,
    }
    if args.json:
        _write_json(args.json, summary)
    print(json.dumps({k: v for k, v in summary.items() if k not in ("concepts", "stats")}),
          flush=True)
    return 130 if interrupted else 0


# ---------------------------------------------------------------------------------------------
# smcl experiment


def experiment(args: argparse.Namespace) -> int:
    """Run ``smcl experiment`` (`app.experiment.main`); a signal stops it with a message."""
    from app.experiment import main as experiment_main

    _check_output(args.json, "--json")
    _check_output(args.save_concepts, "--save-concepts", directory=True)
    _check_output(args.save_dir, "--save", directory=True)
    try:
        with _interruptible() as requested:
            return experiment_main(args, stop=requested)
    except KeyboardInterrupt:
        where = (f"the concepts of the learning sessions finished so far are in "
                 f"{args.save_concepts}" if getattr(args, "save_concepts", None)
                 else "nothing was saved (give --save-concepts DIR to keep each learning "
                      "session's concepts)")
        print(f"\nsmcl experiment: interrupted; {where}", file=sys.stderr, flush=True)
        return 130


# ---------------------------------------------------------------------------------------------
# smcl summary


def summary(args: argparse.Namespace) -> int:
    """Run ``smcl summary`` (`app.summary.main`)."""
    from app.summary import main as summary_main

    _check_output(args.json, "--json")
    return summary_main(args)


# ---------------------------------------------------------------------------------------------
# smcl view


def view(args: argparse.Namespace) -> int:
    """Run ``smcl view``: open a recording natively, or in the web viewer on loopback."""
    from app.viewer import WebViewer, has_display, open_native, wait_forever

    path = Path(args.file)
    if path.is_dir():
        raise RunError(f"{path}: is a directory; give a .rrd recording")
    if not path.is_file():
        raise RunError(f"{path}: no such file")
    if path.suffix.lower() != ".rrd":
        raise RunError(f"{path}: expected a .rrd recording (smcl run --save, smcl learn --save)")
    _check_output(args.screenshot, "--screenshot", (".png",))
    if args.screenshot:
        return _screenshot(path, args.screenshot)
    if has_display() and not args.web:
        return open_native([path])
    viewer = WebViewer([path], bind=args.bind).start()
    try:
        with _interruptible():
            wait_forever(f"serving {path} at {viewer.url} (Ctrl-C to stop)")
    finally:
        viewer.stop()
    return 0


def _screenshot(path: Path, png: str) -> int:
    from app.viewer import ViewerError, WebViewer, browse, check_browser

    try:
        check_browser()  # before a viewer is started for nothing
    except ViewerError as exc:
        raise RunError(str(exc)) from exc
    with WebViewer([path]) as viewer:
        try:
            report = browse(viewer.url, screenshot=png, timeout=900)
        except ViewerError as exc:
            raise RunError(str(exc)) from exc
    print(f"loaded {len(report.rrd)} bytes in {report.seconds_to_load:.1f} s; saved {png}")
    for error in report.errors:
        print(f"viewer reported: {error}", file=sys.stderr)
    return 1 if report.errors else 0


if __name__ == "__main__":
    sys.exit(main())
