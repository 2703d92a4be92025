"""The rerun observer: everything a session does, logged to rerun timelines.

The learner knows nothing of rerun. `Recorder` is an observer of `app.session.Session`: after each
control step it reads the step record, the learner's events and the learner's state (its change
detector and its three memories) and logs them. Entity paths map to subsystems and are the origins
of the default blueprint (`app.blueprint`):

========================  =====================================================================
``/world``                arena, walls, objects coloured by type, the robot's pose, its IR rays
                          coloured by reading, its trail
``/signals``              the 8 IR traces (``/signals/ir``) and the 2 motor commands
                          (``/signals/motor``)
``/cpd``                  per-dimension change scores, the aggregated score, the threshold, the
                          announced change points as markers
``/memory``               sizes of W, SM and LM (``/memory/sizes``) and their contents: every
                          window and every concept's center, labelled with id, n, mu, sigma, dims
``/concepts``             each behavior's activation (``/concepts/activation/<name>``) and the
                          winning behavior (``/concepts/winner``)
``/events``               a text log of every learner event
``/truth``                evaluation only: the nearest thing's type and its surface distance
========================  =====================================================================

Timelines: `STEP` (sequence, the control step), `SIM_TIME` (duration, simulated seconds) and, in
experiments, `SESSION` (sequence, the session's index).

Per-step values are buffered and sent with one ``send_columns`` call per entity per flush (about
170x faster than one ``rr.log`` per value); the buffers are flushed at least every
`FLUSH_SECONDS` of wall time so that a live viewer updates several times a second. Events, which
are rare, are ``rr.log``ged as they happen.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import rerun as rr

# --- timelines
STEP = "step"
SIM_TIME = "sim_time"
SESSION = "session"

# --- entity paths (the blueprint's origins)
WORLD = "/world"
SIGNALS = "/signals"
CPD = "/cpd"
MEMORY = "/memory"
CONCEPTS = "/concepts"
EVENTS = "/events"
TRUTH = "/truth"

IR_PATH = f"{SIGNALS}/ir"
MOTOR_PATH = f"{SIGNALS}/motor"
ROBOT_PATH = f"{WORLD}/robot"
RAYS_PATH = f"{ROBOT_PATH}/ir"
TRAIL_PATH = f"{WORLD}/trail"
SCORES_PATH = f"{CPD}/scores"
AGGREGATE_PATH = f"{CPD}/aggregate"
THRESHOLD_PATH = f"{CPD}/threshold"
CHANGE_POINTS_PATH = f"{CPD}/change_points"
SIZES_PATH = f"{MEMORY}/sizes"
ACTIVATION_PATH = f"{CONCEPTS}/activation"
WINNER_PATH = f"{CONCEPTS}/winner"
NEAREST_PATH = f"{TRUTH}/nearest"
DISTANCE_PATH = f"{TRUTH}/distance"
MEMORY_PATHS = {
    "working": f"{MEMORY}/working",
    "short_term": f"{MEMORY}/short_term",
    "long_term": f"{MEMORY}/long_term",
}

FLUSH_SECONDS = 0.25
"""Longest wall-clock time per-step values wait in a buffer before they are sent to a live
viewer (so that it updates four times a second)."""
FILE_FLUSH_SECONDS = 5.0
"""The same for a file or a pipe, where nobody watches live: fewer, larger chunks."""
FLUSH_ROWS = 2048
"""Most rows an entity buffers before it is sent regardless of time."""
TRAIL_EVERY = 20
"""The trail is re-logged every this many steps ..."""
TRAIL_LENGTH = 240
"""... as a strip through the last this many poses, sampled every `TRAIL_SAMPLE` steps (which
divides `TRAIL_EVERY`): 60 s at 20 Hz."""
TRAIL_SAMPLE = 5
TIME_HISTORY = 8192
"""Steps whose simulated time is remembered, to place late change scores on `SIM_TIME`."""
MEMORY_POINTS = 120
"""Windows and concept centers are decimated to at most this many points for display."""

N_SENSORS = 8
N_MOTORS = 2
DIM_NAMES = [f"ir{i}" for i in range(N_SENSORS)] + ["motor_left", "motor_right"]
# One colour per sensorimotor dimension, shared by signals, change scores and memory contents.
DIM_COLORS = np.array(
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
     [140, 86, 75], [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]],
    dtype=np.uint8,
)
TYPE_COLORS = {
    "cylinder": (66, 135, 245),
    "cube": (245, 158, 66),
    "wall": (150, 150, 150),
    "corner": (120, 120, 120),
    "none": (200, 200, 200),
}
EVENT_LEVELS = {
    "ChangePointEvent": "DEBUG",
    "ChangePoint": "DEBUG",
    "Match": "INFO",
    "Discovery": "INFO",
    "Promotion": "INFO",
    "Consolidation": "INFO",
    "Growth": "INFO",
    "Split": "INFO",
    "Eviction": "WARN",
    "FailedDiscovery": "TRACE",
}


# ---------------------------------------------------------------------------------------------
# buffered per-step columns


class ColumnBuffer:
    """Per-step rows of one entity, sent with one ``send_columns`` call per flush.

    Parameters
    ----------
    path : str
        The entity path.
    to_columns : callable
        Turns the stacked values (``(n, ...)`` array) into rerun component columns.
    """

    def __init__(self, path: str, to_columns: Callable[[np.ndarray], Any]) -> None:
        self.path = path
        self.to_columns = to_columns
        self.steps: list[int] = []
        self.times: list[float] = []
        self.values: list[Any] = []

    def __len__(self) -> int:
        return len(self.steps)

    def append(self, step: int, sim_time: float, value: Any) -> None:
        """Add the value of one step."""
        self.steps.append(step)
        self.times.append(sim_time)
        self.values.append(value)

    def flush(self, rec: rr.RecordingStream, session_index: int | None) -> None:
        """Send the buffered rows and empty the buffer."""
        if not self.steps:
            return
        n = len(self.steps)
        indexes = [
            rr.TimeColumn(STEP, sequence=np.asarray(self.steps, dtype=np.int64)),
            rr.TimeColumn(SIM_TIME, duration=np.asarray(self.times, dtype=np.float64)),
        ]
        if session_index is not None:
            indexes.append(rr.TimeColumn(SESSION, sequence=np.full(n, session_index, np.int64)))
        values = np.asarray(self.values)
        rec.send_columns(self.path, indexes=indexes, columns=self.to_columns(values))
        self.steps.clear()
        self.times.clear()
        self.values.clear()


def _scalars(values: np.ndarray) -> Any:
    return rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64))


def _poses(values: np.ndarray) -> Any:
    # rows: x, y, yaw -> a translation and a rotation about z
    n = len(values)
    translation = np.zeros((n, 3))
    translation[:, :2] = values[:, :2]
    half = values[:, 2] / 2
    quaternion = np.zeros((n, 4))
    quaternion[:, 2], quaternion[:, 3] = np.sin(half), np.cos(half)
    return rr.Transform3D.columns(translation=translation, quaternion=quaternion)


def _ray_colors(values: np.ndarray) -> Any:
    # rows: the 8 readings -> one colour per ray
    n, k = values.shape
    colors = reading_colors(values.reshape(-1))
    return rr.LineStrips3D.columns(colors=colors).partition([k] * n)


# ---------------------------------------------------------------------------------------------
# small readers: tolerate the world's and learner's attributes arriving in later issues


def _get(obj: Any, *names: str, default: Any = None) -> Any:
    """Return the first of `names` that `obj` has (attribute or key), else `default`."""
    for name in names:
        if isinstance(obj, dict) and name in obj:
            return obj[name]
        if hasattr(obj, name):
            return getattr(obj, name)
    return default


def reading_colors(readings: np.ndarray) -> np.ndarray:
    """Return the RGBA colours of IR rays: grey at 0 (nothing seen), red at 1 (touching)."""
    r = np.clip(np.asarray(readings, dtype=float), 0.0, 1.0)
    return np.column_stack([90 + 165 * r, 90 * (1 - r), 90 * (1 - r), 100 + 155 * r]).astype(
        np.uint8)


def step_quaternion(theta: float) -> tuple[float, float, float, float]:
    """Quaternion ``(x, y, z, w)`` of a rotation by `theta` about the z axis."""
    return 0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2)


def describe_event(event: Any) -> str:
    """One readable line for a learner event: its kind, then its fields.

    Known fields are formatted for reading (p-values with 3 significant digits, arrays by shape);
    unknown events are shown by their dataclass fields, so new event types need no change here.
    """
    kind = type(event).__name__
    if dataclasses.is_dataclass(event):
        items = [(f.name, getattr(event, f.name)) for f in dataclasses.fields(event)]
    else:
        items = list(vars(event).items()) if hasattr(event, "__dict__") else []
    parts = []
    for name, value in items:
        if isinstance(value, np.ndarray):
            text = f"array{list(value.shape)}" if value.size > 6 else np.array2string(
                value, precision=3, separator=",")
        elif isinstance(value, float | np.floating):
            text = f"{value:.3g}"
        elif isinstance(value, list | tuple) and len(value) > 12:
            text = f"[{len(value)} items]"
        else:
            text = str(value)
        parts.append(f"{name}={text}")
    return f"{kind}: " + " ".join(parts)


# ---------------------------------------------------------------------------------------------
# the observer


class Recorder:
    """Observer of a session that logs the world, signals, learner state and events to rerun.

    Parameters
    ----------
    rec : rerun.RecordingStream
        Where to log (its sink is set by the caller: file, gRPC, stdout ...).
    session_index : int or None
        In experiments, the session's index on the `SESSION` timeline.
    flush_seconds : float
        Longest wall-clock time values wait in the buffers: `FLUSH_SECONDS` for a live viewer,
        `FILE_FLUSH_SECONDS` for a file.
    """

    def __init__(self, rec: rr.RecordingStream, *, session_index: int | None = None,
                 flush_seconds: float = FLUSH_SECONDS) -> None:
        if flush_seconds <= 0:
            raise ValueError(f"flush_seconds must be positive, got {flush_seconds}")
        self.rec = rec
        self.session_index = session_index
        self.flush_seconds = flush_seconds
        self.buffers: dict[str, ColumnBuffer] = {}
        self._last_flush = time.monotonic()
        self._reset_state()

    def _reset_state(self) -> None:
        self._winner: str | None = None
        self._nearest: str | None = None
        self._trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_LENGTH)
        self._memory_slots: dict[str, dict[Any, tuple[int, Any, str]]] = {
            m: {} for m in MEMORY_PATHS}
        self._serial = 0
        self._lo = np.full(N_SENSORS + N_MOTORS, np.inf)
        self._hi = np.full(N_SENSORS + N_MOTORS, -np.inf)
        self._activation_buffers: dict[str, ColumnBuffer] = {}
        self._last_scored: int | None = None
        self._times: deque[float] = deque(maxlen=TIME_HISTORY)
        self._step = -1
        self._sim_time = 0.0
        self._time_set: tuple[int, float] | None = None
        self._pending = 0
        self._learner: Any = None
        self._sizes_at = -1
        self.rows_logged: dict[str, int] = {}

    # ----- observer protocol

    def on_reset(self, session: Any) -> None:
        """Log what does not change during a session: styles, arena, objects, robot model."""
        self.flush()
        self._reset_state()
        log_series_styles(self.rec)
        world = getattr(session, "world", None)
        if world is not None:
            static = self.session_index is None
            if not static:
                self._log_time((0, 0.0))
            log_world_layout(self.rec, world, static=static)
            log_robot_model(self.rec, world, static=static)
        learner = getattr(session, "learner", None)
        if learner is not None:  # it may start with concepts (``smcl run --concepts``)
            self._step, self._sim_time = 0, 0.0
            self.log_memory_contents(learner)

    def on_step(self, session: Any, record: Any, events: list) -> None:
        """Buffer this step's values, log its events, flush when due."""
        step, t = record.step, record.sim_time
        self._step, self._sim_time = step, t
        self._times.append(t)
        self.log_signals(step, t, record)
        self.log_pose(step, t, record)
        self.log_truth(step, t, record)
        self.log_activations(step, t, record)
        learner = self._learner = session.learner
        if learner is not None:
            self.log_change_scores(step, t, learner)
            if events or step == 0:
                self.log_memory_sizes(step, t, learner)
        for event in events:
            self.log_event(step, event, learner)
        if learner is not None and events:
            self.log_memory_contents(learner)
        self._pending += 1
        if self._pending >= FLUSH_ROWS or time.monotonic() - self._last_flush >= \
                self.flush_seconds:
            self.flush()

    def on_events(self, session: Any, events: list) -> None:
        """Log learner events that came between steps (at the last step) and the memories."""
        learner = self._learner = session.learner
        for event in events:
            self.log_event(self._step, event, learner)
        if learner is not None:
            self.log_memory_sizes(self._step, self._sim_time, learner)
            self.log_memory_contents(learner)

    def on_close(self, session: Any) -> None:
        """Log the final memory sizes and send everything still buffered."""
        if self._learner is not None and self._step >= 0 and self._sizes_at != self._step:
            self.log_memory_sizes(self._step, self._sim_time, self._learner)
        self.flush()

    def flush(self) -> None:
        """Send every buffer's rows now."""
        self._update_ranges()
        for buf in self.buffers.values():
            n = len(buf)
            buf.flush(self.rec, self.session_index)
            self.rows_logged[buf.path] = self.rows_logged.get(buf.path, 0) + n
        self._pending = 0
        self._last_flush = time.monotonic()

    # ----- helpers

    def _log(self, path: str, entity: Any, *, at: tuple[int, float] | None = None) -> None:
        """``rr.log`` at the current step (or at `at`), setting the timelines only if needed."""
        when = (self._step, self._sim_time) if at is None else at
        if self._time_set != when:
            self._log_time(when)
        self.rec.log(path, entity)

    def _buffer(self, path: str, to_columns: Callable[[np.ndarray], Any] = _scalars
                ) -> ColumnBuffer:
        buf = self.buffers.get(path)
        if buf is None:
            buf = self.buffers[path] = ColumnBuffer(path, to_columns)
        return buf

    def _update_ranges(self) -> None:
        """Fold the buffered signals into each dimension's range (to scale memory contents)."""
        ir, motor = self.buffers.get(IR_PATH), self.buffers.get(MOTOR_PATH)
        if ir is None or motor is None or not len(ir) or len(ir) != len(motor):
            return
        sm = np.column_stack([np.asarray(ir.values, dtype=float),
                              np.asarray(motor.values, dtype=float)])
        if sm.shape[1] == self._lo.size:
            np.minimum(self._lo, sm.min(axis=0), out=self._lo)
            np.maximum(self._hi, sm.max(axis=0), out=self._hi)

    # ----- one function per logged thing

    def log_signals(self, step: int, t: float, record: Any) -> None:
        """``/signals``: the 8 IR readings and the 2 motor commands of this step."""
        self._buffer(IR_PATH).append(step, t, record.obs)
        self._buffer(MOTOR_PATH).append(step, t, record.action)

    def log_pose(self, step: int, t: float, record: Any) -> None:
        """``/world/robot``: pose and IR ray colours; ``/world/trail`` every `TRAIL_EVERY` steps."""
        pose = record.info.get("pose")
        if pose is None:
            return
        self._buffer(ROBOT_PATH, _poses).append(step, t, pose)
        self._buffer(RAYS_PATH, _ray_colors).append(step, t, record.obs)
        if step % TRAIL_SAMPLE == 0:
            self._trail.append((float(pose[0]), float(pose[1])))
            if step % TRAIL_EVERY == 0 and len(self._trail) > 1:
                strip = np.zeros((len(self._trail), 3))
                strip[:, :2] = self._trail
                strip[:, 2] = 0.002
                self._log(TRAIL_PATH, rr.LineStrips3D.from_fields(strips=[strip]))

    def log_truth(self, step: int, t: float, record: Any) -> None:
        """``/truth`` (evaluation only): nearest thing's type (on change) and its distance."""
        info = record.info
        nearest = info.get("nearest_type")
        if nearest is not None and nearest != self._nearest:
            self._nearest = str(nearest)
            self._log(NEAREST_PATH, rr.StateChange(state=self._nearest))
        distance = info.get("nearest_distance")
        if distance is not None:
            self._buffer(DISTANCE_PATH).append(step, t, distance)

    def log_activations(self, step: int, t: float, record: Any) -> None:
        """``/concepts``: every behavior's activation; the winner whenever it changes."""
        buffers = self._activation_buffers
        for name, value in record.activations.items():
            buf = buffers.get(name)
            if buf is None:
                path = f"{ACTIVATION_PATH}/{_entity_name(name)}"
                self.rec.log(path, rr.SeriesLines(names=[str(name)]), static=True)
                buf = buffers[name] = self._buffer(path)
            buf.append(step, t, value)
        if record.winner is not None and record.winner != self._winner:
            self._winner = str(record.winner)
            self._log(WINNER_PATH, rr.StateChange(state=self._winner))

    def log_change_scores(self, step: int, t: float, learner: Any) -> None:
        """``/cpd``: the newest per-dimension scores, aggregate and threshold.

        The detector scores a sample some steps after it arrives (the future Hankel matrix needs
        later samples), so values are placed at the step of the sample they score.
        """
        detector = getattr(learner, "detector", None)
        scored_t = getattr(detector, "last_scored_t", None)
        if scored_t is None or scored_t == self._last_scored:
            return
        self._last_scored = scored_t
        at = self._step_of_sample(learner, step, int(scored_t))
        t = self._time_of_step(at, t)
        scores = getattr(detector, "last_scores", None)
        if scores is not None:
            self._buffer(SCORES_PATH).append(at, t, scores)
        aggregate = getattr(detector, "last_aggregate", None)
        if aggregate is not None:
            self._buffer(AGGREGATE_PATH).append(at, t, float(np.max(aggregate)))
        threshold = getattr(getattr(detector, "config", None), "change_threshold", None)
        if threshold is not None:
            self._buffer(THRESHOLD_PATH).append(at, t, threshold)

    def log_memory_sizes(self, step: int, t: float, learner: Any) -> None:
        """``/memory/sizes``: how many windows in W and concepts in SM and LM.

        Logged at the first step, at every step with learner events (the memories change only
        then) and at the last; the series is drawn as steps, so it is right in between.
        """
        self._sizes_at = step
        sizes = [len(getattr(learner, "working_memory", ()) or ()),
                 len(getattr(learner, "short_term", ()) or ()),
                 len(getattr(learner, "long_term", ()) or ())]
        self._buffer(SIZES_PATH).append(step, t, np.array(sizes, dtype=float))

    def log_event(self, step: int, event: Any, learner: Any) -> None:
        """``/events``: one text line per learner event; change points also as ``/cpd`` markers."""
        kind = type(event).__name__
        self._log(EVENTS, rr.TextLog(describe_event(event),
                                     level=EVENT_LEVELS.get(kind, "INFO")))
        if kind.startswith("ChangePoint"):
            t_event = getattr(event, "t", None)
            at = step if t_event is None or learner is None else self._step_of_sample(
                learner, step, int(t_event))
            score = float(getattr(event, "score", 1.0) or 1.0)
            self._log(CHANGE_POINTS_PATH, rr.Scalars([score]),
                      at=(at, self._time_of_step(at, self._sim_time)))

    def log_memory_contents(self, learner: Any) -> None:
        """``/memory/<memory>/<item>``: each window / concept center, re-logged when it changes.

        Every item keeps a slot (a row of its memory's column in the 2D memory view) and a name
        (``c<id>`` for a concept, ``w<serial>`` for a window) for as long as it stays in memory,
        so only new or changed items are logged, and removed ones are cleared.
        """
        for column, (memory, attr) in enumerate(
            [("working", "working_memory"), ("short_term", "short_term"),
             ("long_term", "long_term")]
        ):
            items = list(_get(learner, attr, default=()) or ())
            slots = self._memory_slots[memory]
            current = {_item_key(item): item for item in items}
            for key in [k for k in slots if k not in current]:
                _, _, name = slots.pop(key)
                self._log(f"{MEMORY_PATHS[memory]}/{name}", rr.Clear(recursive=True))
            used = {slot for slot, _, _ in slots.values()}
            for key, item in current.items():
                signature = _item_signature(item)
                if key in slots:
                    slot, old, name = slots[key]
                    if old == signature:
                        continue
                else:
                    slot = next(i for i in range(len(used) + 1) if i not in used)
                    used.add(slot)
                    if key[0] == "id":
                        name = f"c{key[1]}"
                    elif key[0] == "t":
                        name = f"w{key[1]}"
                    else:
                        self._serial += 1
                        name = f"w{self._serial}"
                slots[key] = (slot, signature, name)
                self._update_ranges()
                self._set_now()
                log_memory_item(self.rec, f"{MEMORY_PATHS[memory]}/{name}", item,
                                column=column, row=slot, lo=self._lo, hi=self._hi)

    def _set_now(self) -> None:
        """Set the timelines to the current step (for logging functions outside the class)."""
        when = (self._step, self._sim_time)
        if self._time_set != when:
            self._log_time(when)

    def _log_time(self, when: tuple[int, float]) -> None:
        self.rec.set_time(STEP, sequence=when[0])
        self.rec.set_time(SIM_TIME, duration=when[1])
        if self.session_index is not None:
            self.rec.set_time(SESSION, sequence=self.session_index)
        self._time_set = when

    def _time_of_step(self, at: int, default: float) -> float:
        """Return the simulated time of a recent step (steps arrive in order: look back)."""
        back = self._step - at
        if 0 <= back < len(self._times):
            return self._times[-1 - back]
        return default

    def _step_of_sample(self, learner: Any, step: int, sample: int) -> int:
        """Return the control step at which the learner received sample index `sample`.

        The learner numbers its samples; its ``t`` is the number received so far, so the current
        step holds sample ``t - 1``.
        """
        now = _get(learner, "t")
        if now is None:
            return step
        return step - (int(now) - 1 - sample)


def _entity_name(name: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in str(name))


def _item_key(item: Any) -> tuple[str, int]:
    """Return a concept's id, or a window's change point (its identity while in W)."""
    ident = _get(item, "id")
    if ident is not None:
        return ("id", int(ident))
    t = _get(item, "t")
    return ("t", int(t)) if t is not None else ("obj", id(item))


def _item_signature(item: Any) -> Any:
    data = _center(item)
    return (_get(item, "n"), _get(item, "mu"), data.shape, float(np.sum(data)) if data.size
            else 0.0)


def _center(item: Any) -> np.ndarray:
    """Return an item's signal, a concept's center or a window's samples, as (L, k)."""
    data = _get(item, "center", "signal", "data", "samples", "window", default=item)
    arr = np.asarray(data, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    return arr


# ---------------------------------------------------------------------------------------------
# things logged once, or on change


def log_series_styles(rec: rr.RecordingStream) -> None:
    """Names and colours of every time series (static)."""
    rec.log(IR_PATH, rr.SeriesLines(names=DIM_NAMES[:N_SENSORS], colors=DIM_COLORS[:N_SENSORS]),
            static=True)
    rec.log(MOTOR_PATH, rr.SeriesLines(names=DIM_NAMES[N_SENSORS:],
                                       colors=DIM_COLORS[N_SENSORS:]), static=True)
    rec.log(SCORES_PATH, rr.SeriesLines(names=DIM_NAMES, colors=DIM_COLORS, widths=1.0),
            static=True)
    rec.log(AGGREGATE_PATH, rr.SeriesLines(names=["aggregate"], colors=[(0, 0, 0)], widths=2.0),
            static=True)
    rec.log(THRESHOLD_PATH, rr.SeriesLines(names=["threshold T_c"], colors=[(220, 0, 0)],
                                           widths=1.5), static=True)
    rec.log(CHANGE_POINTS_PATH, rr.SeriesPoints(names=["change point"], colors=[(220, 0, 0)],
                                                markers=["Down"], marker_sizes=[6.0]),
            static=True)
    rec.log(SIZES_PATH, rr.SeriesLines(names=["W", "SM", "LM"],
                                       colors=[(120, 120, 120), (66, 135, 245), (214, 39, 40)],
                                       interpolation_mode="StepAfter"), static=True)
    rec.log(DISTANCE_PATH, rr.SeriesLines(names=["surface distance"], colors=[(90, 90, 90)]),
            static=True)
    rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(TRAIL_PATH, rr.LineStrips3D.from_fields(radii=[0.002], colors=[(60, 60, 60, 160)]),
            static=True)


def log_world_layout(rec: rr.RecordingStream, world: Any, *, static: bool = True) -> None:
    """``/world/arena``, ``/world/walls``, ``/world/objects``: the arena and its objects (static).

    Reads ``world.config`` (arena size, wall and object heights) and ``world.layout`` (kinds,
    centres, sizes as cylinder radius or cube half-side, yaws) of `app.world.World`. In an
    experiment every session has its own layout: there it is logged at the session's start
    (``static=False``) instead of once for all times.
    """
    cfg, layout = world.config, world.layout
    h = cfg.arena_size / 2
    t, wh = cfg.wall_thickness, cfg.wall_height
    corners = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0], [-h, -h, 0]])
    rec.log(f"{WORLD}/arena", rr.LineStrips3D([corners], radii=0.003,
                                               colors=[TYPE_COLORS["wall"]]), static=static)
    # walls in the order of the world's wall ids: +x, -x, +y, -y
    rec.log(f"{WORLD}/walls", rr.Boxes3D(
        centers=[[h + t / 2, 0, wh / 2], [-h - t / 2, 0, wh / 2], [0, h + t / 2, wh / 2],
                 [0, -h - t / 2, wh / 2]],
        sizes=[[t, 2 * h + 2 * t, wh], [t, 2 * h + 2 * t, wh], [2 * h, t, wh], [2 * h, t, wh]],
        colors=[TYPE_COLORS["wall"]], fill_mode="Solid"), static=static)
    if layout is None:
        return
    oh = cfg.object_height
    kinds = list(layout.kinds)
    centers = np.asarray(layout.centers, dtype=float).reshape(-1, 2)
    sizes = np.asarray(layout.sizes, dtype=float)
    yaws = np.asarray(layout.yaws, dtype=float)
    cyl = [i for i, k in enumerate(kinds) if k == "cylinder"]
    cube = [i for i, k in enumerate(kinds) if k == "cube"]
    if cyl:
        rec.log(f"{WORLD}/objects/cylinders", rr.Cylinders3D(
            lengths=np.full(len(cyl), oh), radii=sizes[cyl],
            centers=np.column_stack([centers[cyl], np.full(len(cyl), oh / 2)]),
            colors=[TYPE_COLORS["cylinder"]], labels=[f"cylinder {i}" for i in cyl],
            show_labels=False, fill_mode="Solid"), static=static)
    if cube:
        rec.log(f"{WORLD}/objects/cubes", rr.Boxes3D(
            centers=np.column_stack([centers[cube], np.full(len(cube), oh / 2)]),
            half_sizes=[[s, s, oh / 2] for s in sizes[cube]],
            quaternions=[step_quaternion(y) for y in yaws[cube]],
            colors=[TYPE_COLORS["cube"]], labels=[f"cube {i}" for i in cube],
            show_labels=False, fill_mode="Solid"), static=static)


def log_robot_model(rec: rr.RecordingStream, world: Any, *, static: bool = True) -> None:
    """``/world/robot/body`` and ``/world/robot/ir``: the e-puck and its 8 rays (robot frame).

    The rays are static geometry (from the body's surface outwards for the sensor range, as the
    world casts them); their colours, logged every step, show the readings.
    """
    cfg = world.config
    r, rng, z = cfg.body_radius, cfg.sensor_range, cfg.sensor_height
    rec.log(f"{ROBOT_PATH}/body", rr.Cylinders3D(
        lengths=[cfg.body_height], radii=[r], centers=[[0, 0, cfg.body_height / 2]],
        colors=[(40, 160, 80)], fill_mode="Solid"), static=static)
    rec.log(f"{ROBOT_PATH}/heading", rr.Arrows3D(
        origins=[[0, 0, cfg.body_height + 0.002]], vectors=[[1.3 * r, 0, 0]],
        colors=[(10, 70, 30)], radii=0.004), static=static)
    strips = [np.array([[r * math.cos(a), r * math.sin(a), z],
                        [(r + rng) * math.cos(a), (r + rng) * math.sin(a), z]])
              for a in np.radians(cfg.sensor_bearings_deg)]
    rec.log(RAYS_PATH, rr.LineStrips3D(strips, radii=0.0025,
                                       labels=[f"ps{i}" for i in range(len(strips))],
                                       show_labels=False), static=static)


def log_memory_item(rec: rr.RecordingStream, path: str, item: Any, *, column: int, row: int,
                    lo: np.ndarray, hi: np.ndarray) -> None:
    """One window or concept center as strips in the 2D memory view, with a labelled frame.

    Each dimension gets its own lane (lane ``d`` for sensorimotor dimension ``d``, so lanes mean
    the same everywhere), scaled by the range that dimension took so far in the session. Time
    runs left to right across the frame's width, whatever the item's length (the label gives
    it).
    """
    data = _center(item)
    length, k = data.shape
    dims = _get(item, "dims")
    dims = list(range(k)) if dims is None else [int(d) for d in np.ravel(dims)]
    idx = np.unique(np.linspace(0, length - 1, min(length, MEMORY_POINTS)).astype(int))
    lanes = N_SENSORS + N_MOTORS
    x0, y0 = column * MEMORY_COLUMN_WIDTH, row * (lanes + 3)
    xs = x0 + idx * (MEMORY_COLUMN_WIDTH - 4) / max(length - 1, 1)
    strips, colors = [], []
    for j, d in enumerate(dims[:k]):
        values = data[idx, j]
        if d < lo.size and np.isfinite(hi[d] - lo[d]) and hi[d] - lo[d] > 1e-12:
            base, span = lo[d], hi[d] - lo[d]
        else:  # no range seen yet (concepts loaded before the first step): the item's own
            base, span = values.min(), np.ptp(values)
        norm = (values - base) / span if span > 1e-12 else np.full(idx.size, 0.5)
        ys = y0 + d + 0.9 * (1 - np.clip(norm, 0, 1))
        strips.append(np.column_stack([xs, ys]))
        colors.append(DIM_COLORS[d % len(DIM_COLORS)])
    rec.log(f"{path}/signal", rr.LineStrips2D(strips, colors=colors, radii=0.05))
    rec.log(f"{path}/frame", rr.Boxes2D(mins=[[x0 - 0.3, y0 - 0.3]],
                                        sizes=[[MEMORY_COLUMN_WIDTH - 3.4, lanes + 0.6]],
                                        colors=[(170, 170, 170)], radii=0.03))
    # the label on a point above the frame's corner, so that it hides none of the signal
    rec.log(path, rr.Points2D([[x0 + (MEMORY_COLUMN_WIDTH - 4) / 2, y0 - 1.4]], radii=0.05,
                              colors=[(90, 90, 90)],
                              labels=[memory_label(item, length, dims)], show_labels=True))


MEMORY_COLUMN_WIDTH = 28.0
"""Width of a memory's column in the 2D memory view (W, SM, LM side by side)."""


def memory_label(item: Any, length: int, dims: Iterable[int]) -> str:
    """Return the label of a window or concept: id, n, mu, sigma, dims, length."""
    ident = _get(item, "id")
    if ident is None:
        start = _get(item, "t", "start")
        return f"window at t={start} L={length}" if start is not None else f"window L={length}"
    mu, sigma, n = _get(item, "mu"), _get(item, "sigma"), _get(item, "n")
    kind = _get(item, "kind")
    dims_text = ",".join(str(d) for d in dims)
    text = f"c{ident} n={n} mu={_fmt(mu)} sigma={_fmt(sigma)}\ndims=[{dims_text}] L={length}"
    return f"{text} ({kind})" if kind and kind != "sensorimotor" else text


def _fmt(value: Any) -> str:
    return "?" if value is None else f"{float(value):.3g}"
