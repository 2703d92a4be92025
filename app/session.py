"""One session of the paper's experiment: the world, the behaviors, the learner, step by step.

A `Session` owns a `World`, an `Arbiter` over the behaviors (Avoid and Wander by default) and an
optional learner (any object with ``update(x) -> list of events``). Each control step:

1. the arbiter steps every enabled behavior on the current proximity readings ``obs_t`` and
   the winner's wheel command ``u_t`` is chosen;
2. the world applies ``u_t`` for one control step and returns ``obs_{t+1}``;
3. the sensorimotor vector ``sm_t = [obs_t, u_t]`` (8 + 2 = 10 values) goes to the learner;
4. observers receive a `StepRecord` of step t and the learner's events.

So ``sm_t`` pairs what the robot sensed at time t with the command it issued in response, which
was then applied during ``[t, t + dt)``: the same convention as any recorded stream of a reactive
robot. Only ``obs`` and ``sm`` ever reach the behaviors and the learner; the ground truth in
``info`` goes to observers alone (for evaluation and logging).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from app.behaviors import Avoid, Wander
from app.world import World, WorldConfig
from smcl.behavior import Arbiter, Behavior
from smcl.errors import ConfigError, InputError


@dataclass(frozen=True, slots=True)
class StepRecord:
    """Everything that happened in one control step.

    Attributes
    ----------
    step : int
        Index t of the step (0 for the first).
    sim_time : float
        Simulated time of ``obs``, seconds (``t * dt``).
    obs : numpy.ndarray
        ``(8,)`` proximity readings at time t.
    action : numpy.ndarray
        ``(2,)`` wheel command chosen from ``obs`` and applied during ``[t, t + dt)``.
    sm : numpy.ndarray
        ``(10,)`` the learner's sensorimotor vector ``[obs, action]``.
    info : dict
        The world's info at time t (pose, ground truth): for observers only.
    winner : str
        Name of the behavior that drove the motors.
    activations : dict of str to float
        Activation of every enabled behavior.
    """

    step: int
    sim_time: float
    obs: np.ndarray
    action: np.ndarray
    sm: np.ndarray
    info: dict
    winner: str
    activations: dict


class Observer(Protocol):
    """Anything that watches a session (logging, scoring, statistics)."""

    def on_reset(self, session: Session) -> None:
        """React to the world's reset, before the first step."""

    def on_step(self, session: Session, record: StepRecord, events: list) -> None:
        """React to one step: its record and the learner's events."""

    def on_close(self, session: Session) -> None:
        """React to the session closing."""

    # optional: ``on_events(session, events)``, learner events between steps (`Session.notify`)


def notify_observers(observers: Iterable, session: Any, events: list) -> None:
    """Hand `events` that came between steps to those of `observers` that take them.

    An observer takes them with ``on_events(session, events)``; one without that method is
    skipped. `Session.notify` and ``smcl learn`` (no world, a stand-in session) both use it.
    """
    if not events:
        return
    for o in observers:
        hook = getattr(o, "on_events", None)
        if hook is not None:
            hook(session, events)


class Session:
    """One robot session: a world, its behaviors, and optionally a learner.

    Parameters
    ----------
    world_config : WorldConfig, optional
        The world; paper defaults if None.
    seed : int
        Seeds everything: the world's generator (layout, start pose, sensor noise) is
        ``default_rng(seed)`` and the behaviors' generator (Wander's turns) an independent child
        stream of the same seed, so a noise setting never changes Wander's draws.
    learner : object, optional
        Anything with ``update(x) -> list`` taking the 10-value sensorimotor vector.
    behaviors : sequence of Behavior, optional
        In priority order (ties go to the first). Default: ``[Avoid(), Wander()]``.
    observers : iterable of Observer
        Notified on reset, every step and close.
    stats : bool
        Keep a `SessionStats` observer (stuck time, encounters per type) whose figures `run`
        reports.

    Attributes
    ----------
    world : World
    arbiter : Arbiter
    learner : object or None
    rng : numpy.random.Generator
        The behaviors' generator.
    step_count : int
        Steps taken so far.
    """

    def __init__(self, world_config: WorldConfig | None = None, *, seed: int = 0,
                 learner: Any = None, behaviors: Sequence[Behavior] | None = None,
                 observers: Iterable[Observer] = (), stats: bool = True) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
        if learner is not None and not callable(getattr(learner, "update", None)):
            raise ConfigError(f"learner must have an update(x) method, got {type(learner)!r}")
        self.seed = int(seed)
        self.world = World(world_config)
        self.config = self.world.config
        if behaviors is None:
            behaviors = [Avoid(), Wander()]
        self.arbiter = Arbiter(behaviors)
        self.learner = learner
        self.observers: list[Observer] = list(observers)
        self.stats = SessionStats() if stats else None
        if self.stats is not None:
            self.observers.insert(0, self.stats)
        self.rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(1,)))
        self.step_count = 0
        self.n_events = 0
        self._closed = False
        self._obs, self._info = self.world.reset(seed=self.seed)
        self.arbiter.reset(self.rng)
        for o in self.observers:
            o.on_reset(self)

    @property
    def obs(self) -> np.ndarray:
        """The current proximity readings (those the next step will act on)."""
        return self._obs

    @property
    def info(self) -> dict:
        """The world's current info (ground truth: for observers only)."""
        return self._info

    def step(self) -> StepRecord:
        """Take one control step; see the module docstring for the order of events."""
        if self._closed:
            raise InputError("this Session is closed")
        obs, info = self._obs, self._info
        t = info["sim_time"]
        arb = self.arbiter.step(obs, t)
        action = arb.command
        self._obs, self._info = self.world.step(action)
        sm = np.concatenate((obs, action))
        events = []
        if self.learner is not None:
            events = self.learner.update(sm)
            if events is None:
                events = []
            self.n_events += len(events)
        record = StepRecord(self.step_count, t, obs, action, sm, info, arb.winner,
                            arb.activations)
        self.step_count += 1
        for o in self.observers:
            o.on_step(self, record, events)
        return record

    def run(self, *, steps: int | None = None, minutes: float | None = None) -> dict:
        """Run for a number of steps or of simulated minutes (exactly one of the two).

        Returns
        -------
        dict
            ``seed``, ``steps`` (this run), ``total_steps``, ``sim_seconds`` (since reset),
            ``wall_seconds`` and ``steps_per_second`` (this run), ``real_time_factor``,
            ``cpu_seconds`` and ``steps_per_cpu_second`` (this process's CPU time, a fairer
            figure on a shared machine),
            ``winners`` (share of steps per behavior, this run), ``events`` (learner events
            since reset) and, with ``stats=True``, the `SessionStats` summary under ``stats``.
        """
        if (steps is None) == (minutes is None):
            raise InputError("give exactly one of steps= or minutes=")
        if minutes is not None:
            if not (isinstance(minutes, (int, float)) and math.isfinite(minutes) and minutes >= 0):
                raise InputError(f"minutes must be a finite number >= 0, got {minutes!r}")
            steps = int(round(minutes * 60.0 * self.config.control_hz))
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise InputError(f"steps must be an integer >= 0, got {steps!r}")
        winners: Counter = Counter()
        step = self.step
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(int(steps)):
            winners[step().winner] += 1
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        sim = int(steps) * self.config.control_dt
        out = {
            "seed": self.seed,
            "steps": int(steps),
            "total_steps": self.step_count,
            "sim_seconds": self.step_count * self.config.control_dt,
            "wall_seconds": wall,
            "steps_per_second": steps / wall if wall > 0 else math.inf,
            "real_time_factor": sim / wall if wall > 0 else math.inf,
            "cpu_seconds": cpu,
            "steps_per_cpu_second": steps / cpu if cpu > 0 else math.inf,
            "winners": {k: v / steps for k, v in sorted(winners.items())} if steps else {},
            "events": self.n_events,
        }
        if self.stats is not None:
            out["stats"] = self.stats.summary()
        return out

    def notify(self, events: list) -> None:
        """Hand learner events that came between steps to the observers that take them.

        E.g. `ConceptLearner.consolidate` as a learning session ends. An observer takes them
        with ``on_events(session, events)``; one without that method is skipped.
        """
        if not events:
            return
        self.n_events += len(events)
        notify_observers(self.observers, self, events)

    def close(self) -> None:
        """Close the world and notify the observers. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            for o in self.observers:
                o.on_close(self)
        finally:
            self.world.close()

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class Encounter:
    """One interaction: a maximal run of steps in which Avoid drove the motors.

    Attributes
    ----------
    type : str
        ``"corner"`` when at least ``corner_steps`` of its steps were at a corner, otherwise the
        most frequent ground-truth type among its steps other than ``"none"`` (``"none"`` if all
        were).
    start, length : int
        First step and number of steps.
    mean_obs : numpy.ndarray
        Mean of the eight readings over the encounter.
    mean_action : numpy.ndarray
        Mean wheel command (left, right).
    turn_std : float
        Standard deviation of the turn command ``(right - left) / 2``: near zero for a steady
        curve, large when straight runs alternate with sharp turns.
    steady_turn, steady_turn_std : float
        Mean and standard deviation of the turn command over the encounter's middle, from 5 s
        after its start to 1 s before its end (NaN when shorter): the part that skirts the
        surface, without the first turn and the final turn away.
    purity : float
        Fraction of its steps whose ground-truth type is the encounter's type (a corner's wall
        steps count as its own).
    left_turn : float
        Largest turn command from 2 s after the start to 1 s before the end (NaN when shorter):
        the first turn and the final turn away, always to the left, are left out, so only a
        concave corner makes this large.
    """

    type: str
    start: int
    length: int
    mean_obs: np.ndarray
    mean_action: np.ndarray
    turn_std: float
    steady_turn: float = math.nan
    steady_turn_std: float = math.nan
    purity: float = math.nan
    left_turn: float = math.nan


class SessionStats:
    """Observer measuring how the robot behaves (uses ground truth: evaluation only).

    Parameters
    ----------
    avoid : str
        Name of the Avoid behavior, whose turns at the wheel delimit encounters.
    stuck_window : float
        Seconds over which progress is measured.
    stuck_distance : float
        The robot is *stuck* at a step when it moved less than this (metres) over the preceding
        ``stuck_window`` seconds. Wander's scheduled turns in place count as stuck by this
        definition; ``stuck_avoid_fraction`` counts only the steps where Avoid was driving.
    corner_time : float
        Seconds at a corner that make an encounter a corner encounter.
    """

    def __init__(self, *, avoid: str = "avoid", stuck_window: float = 2.0,
                 stuck_distance: float = 0.01, corner_time: float = 1.0) -> None:
        self.avoid = avoid
        self.stuck_window = stuck_window
        self.stuck_distance = stuck_distance
        self.corner_time = corner_time

    def on_reset(self, session: Session) -> None:
        """Start counting afresh."""
        hz = session.config.control_hz
        self._lag = max(1, int(round(self.stuck_window * hz)))
        self._corner_steps = max(1, int(round(self.corner_time * hz)))
        self._steady_from, self._steady_tail = int(round(5 * hz)), int(round(1 * hz))
        self._inner_from = int(round(2 * hz))
        self._xy: list[tuple[float, float]] = []
        self.steps = 0
        self.stuck_steps = 0
        self.stuck_avoid_steps = 0
        self.min_distance = math.inf
        self.overlap_steps = 0
        self.type_steps: Counter = Counter()
        self.encounters: list[Encounter] = []
        self._open: list | None = None
        # Avoid's own count of encounters splits back-to-back ones (a new obstacle right after
        # the turn away) that a run of Avoid-driven steps alone would merge
        behavior = next((b for b in session.arbiter.behaviors if b.name == self.avoid), None)
        self._avoid = behavior if hasattr(behavior, "encounters") else None
        self._count = -1

    def on_step(self, session: Session, record: StepRecord, events: list) -> None:
        """Accumulate one step."""
        info = record.info
        pose = info["pose"]
        xy = (pose[0], pose[1])
        self._xy.append(xy)
        self.steps += 1
        kind = info["nearest_type"]
        self.type_steps[kind] += 1
        d = info["nearest_distance"]
        if d < self.min_distance:
            self.min_distance = d
        if d <= 0.0:
            self.overlap_steps += 1
        driving = record.winner == self.avoid
        if len(self._xy) > self._lag:
            old = self._xy[-1 - self._lag]
            if math.hypot(xy[0] - old[0], xy[1] - old[1]) < self.stuck_distance:
                self.stuck_steps += 1
                if driving:
                    self.stuck_avoid_steps += 1
        if driving and self._avoid is not None and self._avoid.encounters != self._count:
            self._count = self._avoid.encounters
            if self._open is not None:
                self._close_encounter()
        if driving:
            if self._open is None:
                self._open = [record.step, Counter(), [], []]
            self._open[1][kind] += 1
            self._open[2].append(record.obs)
            self._open[3].append(record.action)
        elif self._open is not None:
            self._close_encounter()

    def on_close(self, session: Session) -> None:
        """Close the encounter in progress, if any."""
        if self._open is not None:
            self._close_encounter()

    def _close_encounter(self) -> None:
        start, kinds, obs, act = self._open
        self._open = None
        if kinds.get("corner", 0) >= self._corner_steps:
            kind = "corner"
        else:
            real = [(n, k) for k, n in kinds.items() if k != "none"]
            kind = max(real)[1] if real else "none"
        act = np.asarray(act)
        turn = (act[:, 1] - act[:, 0]) / 2
        mid = turn[self._steady_from:len(turn) - self._steady_tail]
        inner = turn[self._inner_from:len(turn) - self._steady_tail]
        n = sum(kinds.values())
        same = kinds.get(kind, 0) + (kinds.get("wall", 0) if kind == "corner" else 0)
        self.encounters.append(Encounter(
            type=kind, start=start, length=len(obs), mean_obs=np.mean(obs, axis=0),
            mean_action=act.mean(axis=0), turn_std=float(np.std(turn)),
            steady_turn=float(mid.mean()) if len(mid) else math.nan,
            steady_turn_std=float(mid.std()) if len(mid) else math.nan,
            purity=same / n,
            left_turn=float(inner.max()) if len(inner) else math.nan,
        ))

    def summary(self) -> dict:
        """Figures so far: stuck fractions, distances, encounter counts and profiles per type.

        Every value is a plain number, list, dict or None, so the summary dumps as strict JSON.
        """
        evaluated = max(1, self.steps - self._lag)
        per_type = {}
        for kind in ("cylinder", "cube", "wall", "corner", "none"):
            enc = [e for e in self.encounters if e.type == kind]
            if not enc:
                continue
            lengths = np.array([e.length for e in enc], dtype=float)
            per_type[kind] = {
                "count": len(enc),
                "median_steps": float(np.median(lengths)),
                "mean_obs": np.mean([e.mean_obs for e in enc], axis=0).round(3).tolist(),
                "mean_action": np.mean([e.mean_action for e in enc], axis=0).round(3).tolist(),
                "turn_std": float(np.mean([e.turn_std for e in enc])),
                "steady_turn": _nanmedian([e.steady_turn for e in enc]),
                "steady_turn_std": _nanmedian([e.steady_turn_std for e in enc]),
                "purity": float(np.mean([e.purity for e in enc])),
                "left_turn": _nanmedian([e.left_turn for e in enc]),
            }
        return {
            "stuck_fraction": self.stuck_steps / evaluated,
            "stuck_avoid_fraction": self.stuck_avoid_steps / evaluated,
            "min_distance": self.min_distance if math.isfinite(self.min_distance) else None,
            "overlap_steps": self.overlap_steps,
            "encounters": {k: v["count"] for k, v in per_type.items()},
            "per_type": per_type,
            "time_near": {k: v / max(1, self.steps) for k, v in sorted(self.type_steps.items())},
        }


def _nanmedian(values) -> float | None:
    """Median of the non-NaN values; None (valid JSON, unlike NaN) when there are none."""
    values = [v for v in values if not math.isnan(v)]
    return float(np.median(values)) if values else None
