"""Long-term concepts as behaviors: emulation and recognition (the paper's L0EICA section).

Once a concept reaches long-term memory a behavior is made of it. While it runs it sends the motor
commands stored in the concept's mean ``c`` and compares what the robot senses with what the
concept predicts, on the concept's own sensor dimensions. Its activation is

    a = 1 - e^d / (1 + e^d),   d = (point-wise distance so far) / (steps executed so far),

so a lies in (0, 0.5]: it goes up and down with the concept's ability to predict the signal.

The paper does not say when a concept behavior starts (or restarts) its replay. A fresh replay has
d = 0, hence a = 0.5, and would beat Wander (0.1) at once whatever the robot senses. The trigger is
therefore a choice (``ConceptBehaviorConfig.trigger``); ``"track"`` measured best
(docs/experiment.md):

``"start_match"``
    An idle behavior watches the last ``k`` perceived samples; when they lie within tolerance of
    the first ``k`` samples of the concept (on its sensor dimensions), the replay starts at step
    ``k`` with those ``k`` distances already counted. A concept whose sensors start silent (the
    robot approaching something) would match all the time in free space, so it starts instead at
    an *onset*: the sample the perceived sensors leave silence is aligned with the sample the
    concept's sensors do. A replay ends at the end of the concept, or is abandoned once its mean
    distance exceeds ``abort_distance``; the behavior is then idle, with activation 0, until the
    next trigger.
``"loop"``
    The most literal reading of the paper: the replay runs from the first step, restarts at the
    end, and never idles.
``"track"`` (ours, default)
    The replay follows the robot's phase within the concept: at every step the last
    ``track_length`` perceived samples are aligned with the concept at their best offset (the
    pattern matcher's sliding distance), the replay position is the sample after that stretch,
    and ``d`` is their mean distance there. Silence (nothing in range) idles the behavior. Where
    the robot meets an object decides which part of the concept it lives through first (a
    cube's corners come at any phase); a replay that can only run forward from its start loses
    the phase, a tracking one keeps it.

What a tracking behavior aligns the robot's recent senses with is ``ConceptBehaviorConfig.model``:

``"center"`` (the paper's concept)
    The concept's mean time series ``c``, on the concept's own sensor dimensions.
``"exemplars"`` (ours, default)
    The concept's exemplars (``Concept.exemplars``: its newest instances as the robot lived them,
    all sensors, with some context each side): the best stretch of any of them. A mean of
    instances met at different distances and angles is none of them, and a concept's own
    dimensions are only those where its first two instances agreed; the instances themselves,
    on every sensor, say more. A concept without exemplars (the learner kept none) falls back to
    its center.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from smcl.behavior import Behavior
from smcl.errors import ConfigError, check_vector

TRIGGERS = ("start_match", "loop", "track")
COMPARES = ("sensorimotor", "sensors")
MODELS = ("exemplars", "center")
TIE_BREAKS = ("count", "share")


class ConceptLike(Protocol):
    """What a concept behavior needs of a concept (``smcl.concept.Concept`` has all of it)."""

    id: int
    center: np.ndarray  # (L, len(dims))
    dims: tuple[int, ...]


@dataclass(frozen=True)
class ConceptBehaviorConfig:
    """How concept behaviors start, stop and score.

    Parameters
    ----------
    trigger : {"track", "start_match", "loop"}
        When a replay starts and where it is; see the module docstring. Default ``"track"``.
    compare : {"sensorimotor", "sensors"}
        What the prediction error is measured on. ``"sensors"`` (default) is the paper's reading:
        the perceived sensors against the concept's, on its sensor dimensions.
        ``"sensorimotor"`` adds the motor dimensions: the command actually executed (by whichever
        behavior won) against the concept's. The idea: while Avoid drives it holds the side
        sensor near its set point whatever it follows, so the effort it takes (the wheel
        commands) should say what is followed. Measured, it did not help (docs/experiment.md).
    start_length : int
        ``k``: how many leading samples of the concept must match to start a replay.
    start_tolerance : float
        Largest mean point-wise distance (summed over the concept's sensor dimensions) between the
        last ``k`` perceived samples and the concept's first ``k`` that starts a replay.
    silence_level : float
        Sensor readings at or below this count as silence (nothing in range); a concept whose
        sensors start silent is started at an onset, see the module docstring.
    abort_distance : float
        A running replay whose mean distance exceeds this is abandoned (``start_match`` only).
    track_length : int
        Samples aligned at each step with ``trigger="track"`` (default 20 = 1 s; 10 to 40
        measured within 1.5 points of each other, 80 worse: docs/experiment.md).
    model : {"exemplars", "center"}
        What ``trigger="track"`` aligns with: the concept's exemplars on all sensors (default) or
        its center on its own sensor dimensions (the paper's concept); see the module docstring.
        The other triggers always replay the center.
    prior : float
        ``λ``, how much a concept's frequency counts in recognition (`recognise`): of the
        concepts still tied after the `lookback`, the one with the least ``d - λ ln n`` wins,
        ``n`` its instances. 0 with ``lookback=()`` is the paper's reading, the most active
        concept. Default 1e-5 (ours): a prior that decides only between near-equal distances.
        Steady wall following is a fixed point of the simulation that the exemplars of several
        concepts hold exactly (``d = 0`` for all of them), and the paper's rule then picks
        whichever concept comes first; the prior picks the one met most often. Measured:
        docs/experiment.md.
    lookback : tuple of int
        How `recognise` breaks ties (ours): the concepts whose ``d`` (the distance the
        activation stands for: over the last ``track_length`` samples with the default
        horizon) lies within `tie` of the least are compared again over the last
        ``m * track_length`` samples, for each ``m`` in turn (in the order given), before the
        prior decides among those still tied. ``()`` (the reading before): the prior alone.
        Only tracking behaviors on exemplars can look back; a length that one of the tied
        behaviors cannot give is skipped. Default ``(2,)``: 2 s (since session 20; ``(2, 4)``,
        2 s then 4 s, before: a corner concept holds the wall following before and after its
        turn, and over 4 s the turn it holds wins it the wall steps after a turn). Measured:
        docs/experiment.md.
    tie : float
        Mean distances within this of the least count as tied (default 1e-3). Steady wall
        following gives several concepts ``d = 0`` to the last bit, and near it they differ by
        little more than the sensors' noise; 1e-9 (exact ties only) and 1e-2 measured worse.
    tie_break : {"count", "share"}
        How `recognise` decides among the behaviors still tied after the `lookback`.
        ``"share"`` (ours, default): the concept for which what the robot senses is most
        typical, the largest share of its exemplars' 1-s stretches within `tie` of the least
        distance (`ConceptBehavior.share_within`), then the count. A concept that only passes
        through a state (a corner concept holds wall following before and after its turn) then
        gives that state to the concept that lives in it (the wall concept). ``"count"`` (the
        default before): the least ``d - λ ln n``, the concept met most often. Measured over
        experiment seeds 0-7 (docs/experiment.md): 82.4 % against 81.3 %, 80.4 % against 78.8 %
        on seeds 5-7, which chose nothing; a partial concept wins more of the ties with its
        full one.
    share_margin : int
        With ``tie_break="share"``: the share counts only the stretches at least this many
        samples from either end of their exemplar (ours), so that it is taken over the
        instance the concept was matched on, not over the context kept around it
        (``LearnerConfig.exemplar_margin``, 50 samples each side). The context (silence, the
        approach, the leaving) is much alike across types and dilutes every concept's share
        with stretches that say nothing of the type; over the instance a wall concept's share
        of steady following stands clearer above a corner concept's, whose instance holds its
        turn. Default 50 (since session 14); 0, every stretch the tracking may choose, is the
        rule before. Tracking and the lookback use every stretch either way. Measured:
        docs/experiment.md.
    velocity : float
        ``w`` (ours): with ``model="exemplars"``, each sample of a stretch is compared on its
        sensors and on their change since the sample before, weighted by ``w`` (a reading
        ``x_t`` becomes ``[x_t, w (x_t - x_(t-1))]`` on both sides, the change within its
        exemplar for a stored sample, 0 at an exemplar's first sample and at a behavior's first
        reading). 0 (default): the readings alone. Meant to tell a cube's corner from a
        cylinder's arc by how a surface comes and goes, not only where it is: measured, it
        raises the ground-truth ceiling by a point and leaves the protocol where it was
        (docs/experiment.md).
    horizon : int or None
        None (the paper): ``d`` is the distance summed since the replay started over the steps
        executed since. An integer H (ours): ``d`` is an exponentially weighted mean with a time
        constant of H steps, so that the activation follows how well the concept predicts
        *now*, not the average since its start (where every concept of an approach looks
        alike). With ``"track"`` each step's distance is already that of the last
        ``track_length`` samples at their best phase, and H = 1 (default: no further
        averaging) measured best; with ``"start_match"`` H = 40 (2 s) did. Measured:
        docs/experiment.md.
    """

    trigger: str = "track"
    compare: str = "sensors"
    start_length: int = 10
    start_tolerance: float = 0.05
    silence_level: float = 0.02
    abort_distance: float = 1.0
    horizon: int | None = 1
    track_length: int = 20
    model: str = "exemplars"
    prior: float = 1e-5
    lookback: tuple[int, ...] = (2,)
    tie: float = 1e-3
    tie_break: str = "share"
    share_margin: int = 50
    velocity: float = 0.0

    def __post_init__(self) -> None:
        """Reject settings that cannot work."""
        if self.compare not in COMPARES:
            raise ConfigError(f"compare must be one of {COMPARES}, got {self.compare!r}")
        if self.model not in MODELS:
            raise ConfigError(f"model must be one of {MODELS}, got {self.model!r}")
        if self.tie_break not in TIE_BREAKS:
            raise ConfigError(f"tie_break must be one of {TIE_BREAKS}, got {self.tie_break!r}")
        if self.trigger not in TRIGGERS:
            raise ConfigError(f"trigger must be one of {TRIGGERS}, got {self.trigger!r}")
        if self.horizon is not None and (not isinstance(self.horizon, int) or self.horizon < 1):
            raise ConfigError(f"horizon must be None or an integer >= 1, got {self.horizon!r}")
        if not isinstance(self.track_length, int) or self.track_length < 2:
            raise ConfigError(f"track_length must be an integer >= 2, got {self.track_length!r}")
        if not isinstance(self.start_length, int) or self.start_length < 1:
            raise ConfigError(f"start_length must be an integer >= 1, got {self.start_length!r}")
        lookback = tuple(self.lookback) if isinstance(self.lookback, (tuple, list)) else None
        if lookback is None or any(isinstance(m, bool) or not isinstance(m, (int, np.integer))
                                   or m < 2 for m in lookback):
            raise ConfigError(f"lookback must be a tuple of integers >= 2, got {self.lookback!r}")
        object.__setattr__(self, "lookback", tuple(int(m) for m in lookback))
        if isinstance(self.tie, bool) or isinstance(self.prior, bool):
            raise ConfigError(f"tie and prior must be numbers, got {self.tie!r}, {self.prior!r}")
        if (isinstance(self.share_margin, bool) or not isinstance(self.share_margin, int)
                or self.share_margin < 0):
            raise ConfigError(f"share_margin must be an integer >= 0, got {self.share_margin!r}")
        if isinstance(self.velocity, bool) or not isinstance(self.velocity, (int, float)):
            raise ConfigError(f"velocity must be a number, got {self.velocity!r}")
        for name in ("start_tolerance", "silence_level", "abort_distance", "prior", "tie",
                     "velocity"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")


def activation_of(mean_distance: float) -> float:
    """Return the paper's activation ``1 - e^d / (1 + e^d)`` of a mean distance ``d >= 0``.

    Written as ``1 / (1 + e^d)``, which is the same number without overflow for large ``d``.
    """
    return float(1.0 / (1.0 + np.exp(min(mean_distance, 700.0))))


def distance_of(activation: float) -> float:
    """Return the mean distance ``d`` an activation ``1 / (1 + e^d)`` stands for.

    The inverse of `activation_of`, for ``0 < activation <= 0.5``.
    """
    return float(np.log((1.0 - activation) / activation))


def recognise(behaviors, floor: float) -> ConceptBehavior | None:
    """Return the concept behavior that recognises what the robot senses now, or None.

    Among the behaviors active above `floor` (Wander's activation), with ``d = ln((1 - a) / a)``
    the mean distance each one's activation ``a`` stands for:

    1. with a ``config.lookback`` (default), those whose ``d`` lies within ``config.tie`` of the
       least are tied; for each ``m`` of the lookback in turn, the tied ones are compared by
       their distance over the last ``m`` track lengths (`ConceptBehavior.distance_over`) and
       those within ``tie`` of the least stay tied. A length that some tied behavior cannot
       give (no exemplar bank, too few readings) is skipped. A part tied with its whole
       (`ConceptBehavior.defer_to`: never more active than it) leaves the tie to it.
    2. Of those left, the one with the least ``d - λ ln n`` wins: ``n`` its concept's instances
       (``concept.n``; 1 for a concept without a count), ``λ`` the shared ``config.prior``.
       With ``config.tie_break = "share"`` (and a lookback) the one with the largest share of
       its exemplars' stretches within ``tie`` of the least ``d`` wins first
       (`ConceptBehavior.share_within`; a behavior without exemplars has share 0), and
       ``d - λ ln n`` decides between equal shares.

    With ``prior = 0`` and ``lookback = ()`` this is the most active one (the paper's rule); the
    first in order wins an exact tie, but a whole wins it over its part.

    Parameters
    ----------
    behaviors : iterable of ConceptBehavior
        The concept behaviors, all with the same ``config.prior``, ``lookback`` and ``tie``.
    floor : float
        A behavior counts as active above this.

    Returns
    -------
    ConceptBehavior or None
        None when no behavior is active.

    Raises
    ------
    ConfigError
        If the behaviors' priors, lookbacks, ties, tie-breaks or share margins differ: their
        scores are then not on one scale.
    """
    behaviors = list(behaviors)
    rules = {(b.config.prior, tuple(getattr(b.config, "lookback", ())),
              getattr(b.config, "tie", 0.0), getattr(b.config, "tie_break", "count"),
              getattr(b.config, "share_margin", 0))
             for b in behaviors}
    if len(rules) > 1:
        raise ConfigError("the concept behaviors given to recognise must share one prior, "
                          f"lookback, tie, tie_break and share_margin, got {sorted(rules)}")
    prior, lookback, tie, tie_break, _ = rules.pop() if rules else (0.0, (), 0.0, "count", 0)
    active = [b for b in behaviors if b.activation > floor]
    if not active:
        return None
    if prior == 0 and not lookback:
        top = max(b.activation for b in active)
        return _whole_of_equals([b for b in active if b.activation == top])[0]
    d = [distance_of(b.activation) for b in active]
    if lookback:
        least = min(d)
        tied = [i for i, x in enumerate(d) if x <= least + tie]
        for m in lookback:
            if len(tied) < 2:
                break
            longer = [active[i].distance_over(m) for i in tied]
            if any(x is None for x in longer):
                continue
            least = min(longer)
            tied = [i for i, x in zip(tied, longer, strict=True) if x <= least + tie]
    else:
        tied = range(len(active))
    kept = {id(b) for b in _whole_of_equals([active[i] for i in tied])}
    tied = [i for i in tied if id(active[i]) in kept]
    if tie_break == "share" and lookback and len(tied) > 1:
        level = min(d) + tie
        share = {i: active[i].share_within(level) for i in tied}
        most = max(share.values())
        tied = [i for i in tied if share[i] == most]
    best, best_score = None, np.inf
    for i in tied:
        n = max(float(getattr(active[i].concept, "n", 1)), 1.0)
        score = d[i] - prior * float(np.log(n))
        if score < best_score:
            best, best_score = active[i], score
    return best


def _whole_of_equals(tied: list) -> list:
    """Drop from `tied` every behavior one of whose wholes (`ConceptBehavior.defer_to`) is in it.

    A whole is at least as active as each of its parts; where they are equal, the whole wins.
    """
    present = {id(b) for b in tied}
    return [b for b in tied if not any(id(w) in present for w in getattr(b, "wholes", ()))]


class ConceptBehavior(Behavior):
    """A behavior that replays a long-term concept and scores how well it predicts the sensors.

    Parameters
    ----------
    concept : ConceptLike
        The concept: its mean time series ``center`` over its dimensions ``dims``.
    n_sensors, n_motors : int
        Layout of the sensorimotor vector ``[sensors..., motors...]`` the concept was learned on.
    config : ConceptBehaviorConfig, optional
        Trigger and scoring settings.

    Notes
    -----
    Motor dimensions missing from the concept (the learner puts constant motor dimensions back,
    so this is rare) are commanded 0. ``replay_step`` is the index into the concept of the sample
    being executed, or None while idle.
    """

    def __init__(self, concept: ConceptLike, n_sensors: int, n_motors: int,
                 config: ConceptBehaviorConfig | None = None) -> None:
        super().__init__(f"concept-{concept.id}", n_motors, activation=0.0)
        self.config = config or ConceptBehaviorConfig()
        center = np.asarray(concept.center, dtype=float)
        dims = tuple(int(d) for d in concept.dims)
        if center.ndim != 2 or center.shape[1] != len(dims) or center.shape[0] < 1:
            raise ConfigError(
                f"concept {concept.id}: center must have shape (L, {len(dims)}), got {center.shape}"
            )
        if any(d < 0 or d >= n_sensors + n_motors for d in dims):
            raise ConfigError(
                f"concept {concept.id}: dims {dims} outside 0..{n_sensors + n_motors - 1}"
            )
        self.concept = concept
        self.n_sensors = n_sensors
        cols = np.arange(len(dims))
        dims_arr = np.asarray(dims)
        self._sensor_cols = cols[dims_arr < n_sensors]
        self._sensor_idx = dims_arr[dims_arr < n_sensors]
        self._motor_cols = cols[dims_arr >= n_sensors]
        self._motor_idx = dims_arr[dims_arr >= n_sensors] - n_sensors
        self._predicted = center[:, self._sensor_cols]
        self._motors = center[:, self._motor_cols]
        self.length = center.shape[0]
        k = min(self.config.start_length, self.length)
        self._k = k
        self._start = self._predicted[:k]
        active = np.flatnonzero(np.any(self._predicted > self.config.silence_level, axis=1))
        # index of the concept's onset when its sensors start silent, else None
        self._onset = int(active[0]) if active.size and active[0] > 0 else None
        self._window_cache: np.ndarray | None = None
        self._bank = None
        self._newest = None  # the concept's newest exemplar the bank was built with
        self.wholes: list[ConceptBehavior] = []     # the behaviors this one defers to
        self.parts: list[ConceptBehavior] = []      # the behaviors that defer to this one
        if self.config.trigger == "track" and self.config.model == "exemplars":
            self._build_bank()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Go idle and forget the recent sensor history."""
        keep = self.config.track_length if self.config.trigger == "track" else self._k + 1
        if self._bank is not None:  # enough readings for a rebuilt bank to look back as far
            keep *= max(self.config.lookback, default=1)
            keep += self.config.velocity > 0  # and the reading before, for the first's change
        self._history: deque[np.ndarray] = deque(maxlen=keep)
        self.replay_step: int | None = None
        self._executing: int | None = None  # replay position of this step, for executed()
        self._distance_sum = 0.0
        self._steps = 0
        self.activation = 0.0
        self.raw_activation = 0.0
        self.command = np.zeros(self.n_motors)
        self._raw_command = self.command
        self.lifted_by: ConceptBehavior | None = None
        self.replays_started = 0
        self._quiet = 0
        if self._bank is not None:
            self._bank.reset()
        if self.config.trigger == "loop":
            self._begin(0, 0.0, 0)

    @property
    def mean_distance(self) -> float | None:
        """Point-wise distance so far divided by the steps executed so far (None while idle)."""
        return self._distance_sum / self._steps if self._steps else None

    def _begin(self, at: int, distance_sum: float, steps: int) -> None:
        self.replay_step = at
        self._distance_sum = distance_sum
        self._steps = steps
        self.replays_started += 1

    def _idle(self) -> None:
        self.replay_step = None
        self._distance_sum = 0.0
        self._steps = 0

    # ------------------------------------------------------------------ one control step
    def defer_to(self, *wholes: ConceptBehavior) -> None:
        """Make this behavior a part of each of `wholes` (none: of none), in place of before.

        A whole's evidence is its own and its parts' (`settle`): its activation is the largest
        of its own and its parts' (theirs lifted by their own parts in turn), it proposes the
        command of the one that gives it, and it looks back (`distance_over`) and counts typical
        stretches (`share_within`) over all of their exemplars. So a part is never more active
        than any of its wholes, and `recognise` gives a tie between them to a whole: when a
        piece of a longer pattern fits what the robot senses, the longer pattern is credited. A
        piece may belong to several longer patterns. Which concept is part of which is for the
        caller to find, without ground truth (`smcl.subsumption.find_parts`).

        Raises
        ------
        ConfigError
            If a whole is not a concept behavior, is this one or, following wholes from it,
            leads back to this one. A refused call changes nothing.
        """
        for whole in wholes:
            if not isinstance(whole, ConceptBehavior):
                raise ConfigError(f"{self.name} can defer only to a concept behavior, got "
                                  f"{type(whole).__name__}")
            above, seen = [whole], set()
            while above:
                at = above.pop()
                if at is self:
                    raise ConfigError(f"{self.name} cannot defer to {whole.name}: the chain of "
                                      "wholes from it leads back to itself")
                if id(at) not in seen:
                    seen.add(id(at))
                    above += at.wholes
        for whole in self.wholes:
            whole.parts.remove(self)
        self.wholes = list(dict.fromkeys(wholes))
        for whole in self.wholes:
            whole.parts.append(self)

    def settle(self) -> None:
        """Take the parts' evidence (`defer_to`): the most active of this one and its parts.

        Parts settle first (they may be wholes of their own parts). Computed afresh from this
        step's own activations, so settling again changes nothing. ``lifted_by`` is the part
        whose evidence won, None when this behavior's own did.
        """
        self.activation, self.command, self.lifted_by = (self.raw_activation,
                                                         self._raw_command, None)
        for part in self.parts:
            if not part.enabled:
                continue
            part.settle()
            if part.activation > self.activation:
                self.activation, self.command, self.lifted_by = (part.activation, part.command,
                                                                 part)

    def step(self, sensors: np.ndarray, t: float) -> None:
        """Advance the replay by one sample, or look for a start, and update the activation.

        ``raw_activation`` keeps this behavior's own activation of this step, before its parts'
        evidence is taken in (`settle`).
        """
        self._step(sensors)
        self.raw_activation = self.activation
        self._raw_command = self.command

    def _step(self, sensors: np.ndarray) -> None:
        sensors = check_vector(sensors, self.n_sensors, what="sensor vector")
        if self._bank is not None:
            self._track_exemplars(sensors)
            return
        perceived = sensors[self._sensor_idx]
        self._history.append(perceived)
        if self.config.trigger == "track":
            self._track()
            return
        if self.replay_step is None:
            self._try_start()
        self._executing = self.replay_step
        if self.replay_step is not None:
            p = self.replay_step
            self._add_distance(float(np.sum((perceived - self._predicted[p]) ** 2)))
            self.command = np.zeros(self.n_motors)
            self.command[self._motor_idx] = self._motors[p]
            self.activation = activation_of(self._distance_sum / self._steps)
            self.replay_step = p + 1
            if self.replay_step >= self.length:
                if self.config.trigger == "loop":
                    self._begin(0, 0.0, 0)
                else:
                    self._idle()
            elif (self.config.trigger == "start_match"
                  and self._distance_sum / self._steps > self.config.abort_distance):
                self._idle()
        else:
            self.activation = 0.0
            self.command = np.zeros(self.n_motors)

    def _track(self) -> None:
        recent = np.asarray(self._history)
        k = recent.shape[0]
        silence = self.config.silence_level
        if k < 2 or k > self.length or np.all(recent <= silence) or not self._sensor_cols.size:
            self._idle()
            self._executing = None
            self.activation = 0.0
            self.command = np.zeros(self.n_motors)
            return
        # mean point-wise distance (summed over dims) of the recent stretch at every offset:
        # direct, (L - k + 1) x k x dims products, cheaper than an FFT at these sizes
        d = np.einsum("okd->o", (self._windows(k) - recent[None]) ** 2) * (1.0 / k)
        offset = int(np.argmin(d))
        position = min(offset + k, self.length - 1)
        if self.replay_step is None:
            self.replays_started += 1
        self.replay_step = position
        self._executing = offset + k - 1
        # d: the aligned stretch's mean distance, averaged over steps like a replay's (the
        # running mean since tracking began with horizon=None, else an exponential mean)
        self._add_distance(float(d[offset]))
        self.command = np.zeros(self.n_motors)
        self.command[self._motor_idx] = self._motors[position]
        self.activation = activation_of(self._distance_sum / self._steps)

    def _build_bank(self) -> None:
        exemplars = getattr(self.concept, "exemplars", None) or ()
        self._bank = _ExemplarBank.of(exemplars, self.n_sensors, self.n_motors,
                                      self.config.track_length,
                                      lookback=max(self.config.lookback, default=1),
                                      velocity=self.config.velocity,
                                      share_margin=self.config.share_margin)
        self._newest = exemplars[-1] if exemplars else None

    def _refresh_bank(self) -> None:
        """Rebuild the bank if the concept gained an exemplar (a learner accommodated it)."""
        exemplars = getattr(self.concept, "exemplars", None)
        if exemplars and exemplars[-1] is not self._newest:
            old = self._bank
            self._build_bank()
            if self._bank is None:  # no exemplar long enough any more: keep what we had
                self._bank = old
                return
            for x in self._history:  # the readings the old bank had seen
                self._bank.push(x)

    def _track_exemplars(self, sensors: np.ndarray) -> None:
        self._refresh_bank()
        bank = self._bank
        bank.push(sensors)
        self._history.append(sensors)
        self._quiet = 0 if (sensors > self.config.silence_level).any() else self._quiet + 1
        found = bank.nearest()
        if found is None or self._quiet >= bank.k:  # nothing in range for k steps: idle
            self._idle()
            self._executing = None
            self.activation = 0.0
            self.command = np.zeros(self.n_motors)
            return
        row, distance = found
        if self.replay_step is None:
            self.replays_started += 1
        self.replay_step = int(bank.position[row])
        self._add_distance(distance)
        self.command = bank.command[row].copy()
        self.activation = activation_of(self._distance_sum / self._steps)

    def distance_over(self, m: int) -> float | None:
        """Return the mean distance of the last ``m * track_length`` readings to the exemplars.

        The nearest stretch of any exemplar that long (`_ExemplarBank.nearest_over`); None while
        idle, for a behavior without an exemplar bank, before that many readings, and when no
        exemplar holds a stretch that long.

        A whole with parts (`defer_to`) gives the least over its own exemplars and its parts'.

        Raises
        ------
        ValueError
            If `m` is not an integer from 1 to the largest of ``config.lookback``.
        """
        found = [d for b in self._evidence() if b._bank is not None and b.raw_activation > 0.0
                 and (d := b._bank.nearest_over(m)) is not None]
        return min(found) if found else None

    def share_within(self, level: float) -> float:
        """Return the share of the exemplars' stretches whose distance now is at most `level`.

        Over the valid ``track_length``-long stretches of the exemplar bank (those
        `_ExemplarBank.nearest` may choose), their mean distance to the last readings against
        `level`: how typical of the concept what the robot senses is. 0 while idle and for a
        behavior without an exemplar bank. A whole with parts (`defer_to`) gives the largest of
        its own share and its parts': what is typical of a piece of it is typical of it. (Pooling
        the stretches instead dilutes a part's share with the rest of the whole, and on seed 0
        gave the corner concept the steady wall following a wall part had held:
        docs/experiment.md.)
        """
        return max((b._bank.share(level) for b in self._evidence()
                    if b._bank is not None and b.raw_activation > 0.0), default=0.0)

    def _evidence(self) -> list[ConceptBehavior]:
        """Return this behavior and, with `defer_to`, every enabled part below it."""
        out = [self]
        for part in self.parts:
            if part.enabled:
                out += part._evidence()
        return out

    def _add_distance(self, distance: float) -> None:
        """Count one executed step's distance, forgetting the past at rate 1/H with a horizon."""
        if self.config.horizon is not None:
            keep = 1.0 - 1.0 / self.config.horizon
            self._distance_sum *= keep
            self._steps *= keep
        self._distance_sum += distance
        self._steps += 1

    def _windows(self, k: int) -> np.ndarray:
        """Return the concept's k-long stretches of predicted sensors, (L - k + 1, k, dims)."""
        if self._window_cache is None or self._window_cache.shape[1] != k:
            view = sliding_window_view(self._predicted, k, axis=0)  # (L - k + 1, dims, k)
            self._window_cache = np.ascontiguousarray(view.transpose(0, 2, 1))
        return self._window_cache

    def executed(self, command: np.ndarray) -> None:
        """Add the motor part of the prediction error of the sample just executed.

        With ``compare="sensorimotor"`` the command the arbiter sent is compared with the
        concept's motor channels at the replay position `step` just executed; the activation
        includes it from the next step on.
        """
        if (self.config.compare != "sensorimotor" or self._executing is None
                or not self._motor_cols.size):
            return
        done = np.asarray(command, dtype=float)[self._motor_idx]
        self._distance_sum += float(np.sum((done - self._motors[self._executing]) ** 2))

    def _try_start(self) -> None:
        silence = self.config.silence_level
        if self._onset is not None:
            if (len(self._history) >= 2 and np.all(self._history[-2] <= silence)
                    and np.any(self._history[-1] > silence)):
                self._begin(self._onset, 0.0, 0)
            return
        k = self._k
        if len(self._history) < k or k >= self.length:
            return
        recent = np.asarray(list(self._history)[-k:])
        d = np.sum((recent - self._start) ** 2, axis=1)
        if d.mean() <= self.config.start_tolerance:
            # the first k-1 matched samples count as executed; step() executes sample k-1 now
            self._begin(k - 1, float(d[:-1].sum()), k - 1)


class _ExemplarBank:
    """Every ``k``-long stretch of a concept's exemplars, against the last ``k`` readings.

    The exemplars' sensor columns are laid end to end in one series ``E``. Each step `push`
    computes the point distances ``P_t[j] = |x_t - E[j]|^2`` (summed over all sensors) and
    updates the distance of every stretch, ``D_t[o] = sum_i P_(t-k+1+i)[o+i]``, incrementally by
    the sliding identity

        D_t[o] = D_(t-1)[o-1] + P_t[o+k-1] - P_(t-k)[o-1],

    so a step costs a few passes over ``E`` instead of ``k`` times as many, and a reading
    equal to the one before to the bit (silence, mostly) reuses its ``P``. With a `velocity`
    weight ``w > 0`` every sample is ``[x, w Δx]``, its sensors and their change since the
    sample before (within its exemplar for ``E``, since the last `push` for a reading).
    Stretches that cross from one exemplar into the next, or have no sample after them to
    replay, are never chosen.
    ``D`` is recomputed from the kept ``P`` every `REFRESH` steps so rounding cannot drift.

    Attributes
    ----------
    k : int
        Stretch length.
    position : numpy.ndarray of int
        For each stretch start ``o``: the index, within its exemplar, of the sample after it
        (the replay position).
    command : numpy.ndarray, shape (len(position), n_motors)
        The exemplar's motor commands at that position.
    """

    REFRESH = 1000

    def __init__(self, series, motors, valid, position, k, lookback: int = 1,
                 velocity: float = 0.0, shared: np.ndarray | None = None):
        self.k = k
        self.lookback = lookback
        self.velocity = float(velocity)
        self._e = series
        self._e2 = np.einsum("ij,ij->i", series, series)
        self._n = series.shape[0] - k + 1
        self._invalid = ~valid
        self._invalid_at = np.flatnonzero(self._invalid)  # few: the exemplars' seams and ends
        self._valid = np.flatnonzero(valid)
        # the stretches `share` counts (`share` runs at every tied step: index once)
        self._shared = self._valid if shared is None else np.flatnonzero(shared)
        # P_(t-k+1+i)[i], i < k, lies at row (t - k + 1 + i) mod k of the ring of heads: for
        # each t mod k the flat indices of those k entries, in the order of i
        steps = np.arange(k)
        self._diagonals = [((r + steps) % k) * k + steps for r in range(k)]
        self.position = position
        # for each valid stretch start o: where its exemplar begins in the series (a stretch of
        # m * k samples ending where o's does starts at o - (m - 1) k, which must not lie before)
        self._begins = np.where(valid, np.arange(self._n) + k - position, self._n)
        self._closed_for: dict[int, np.ndarray] = {}
        self.command = motors[np.minimum(np.arange(self._n) + k, series.shape[0] - 1)]
        self.reset()

    @classmethod
    def of(cls, exemplars, n_sensors: int, n_motors: int, k: int, lookback: int = 1,
           velocity: float = 0.0, share_margin: int = 0) -> _ExemplarBank | None:
        """Build the bank of `exemplars` ((L_i, n_sensors + n_motors) arrays); None if none fits.

        `lookback`: the longest stretch, in multiples of ``k``, that `nearest_over` is asked for;
        `velocity`: the weight of each sample's change (`ConceptBehaviorConfig.velocity`);
        `share_margin`: `share` counts only stretches at least that many samples from either
        end of their exemplar (`ConceptBehaviorConfig.share_margin`).
        """
        usable = [np.asarray(e, dtype=float) for e in exemplars]
        usable = [e for e in usable if e.ndim == 2 and e.shape[1] == n_sensors + n_motors
                  and e.shape[0] > k]
        if not usable:
            return None
        series = np.ascontiguousarray(np.concatenate(
            [_with_velocity(e[:, :n_sensors], velocity) for e in usable]))
        motors = np.concatenate([e[:, n_sensors:] for e in usable])
        valid = np.zeros(series.shape[0] - k + 1, dtype=bool)
        shared = np.zeros(series.shape[0] - k + 1, dtype=bool)
        position = np.zeros(series.shape[0] - k + 1, dtype=np.intp)
        begin = 0
        for e in usable:
            starts = np.arange(e.shape[0] - k)  # stretches followed by a sample to replay
            valid[begin + starts] = True
            position[begin + starts] = starts + k
            # valid ones (with no margin, all of them) at least share_margin from either end
            shared[begin + starts[(starts >= share_margin)
                                  & (starts + k <= e.shape[0] - share_margin)]] = True
            begin += e.shape[0]
        return cls(series, motors, valid, position, k, lookback, velocity, shared=shared)

    def reset(self) -> None:
        """Forget the readings seen so far."""
        # D of the last (lookback - 1) k + 1 steps, newest last, for `nearest_over`
        self._past: deque[np.ndarray] = deque(maxlen=(self.lookback - 1) * self.k + 1)
        self._sums = None  # (step, m, sums) of the last nearest_over
        self._p: deque[np.ndarray] = deque(maxlen=self.k + 1)
        self._heads = np.zeros((self.k, self.k))  # P_t[:k] of the last k steps, ring by t % k
        self._heads_flat = self._heads.reshape(-1)  # a view
        self._t = 0
        self._d: np.ndarray | None = None
        self._since_refresh = 0
        self._last: np.ndarray | None = None  # the previous reading, for its change
        self._last_key: bytes | None = None  # the previous sample's bytes, P_t's for reuse

    def push(self, x: np.ndarray) -> None:
        """Take one step's sensor readings ``x`` (n_sensors,)."""
        x = self._sample(x)
        key = x.tobytes()
        if key == self._last_key:  # the same reading to the bit (silence): the same distances
            p = self._p[-1]
        else:
            # e2 - 2 e.x + x.x, in place: the same roundings as the expression, one array
            p = self._e @ x
            p *= -2.0
            p += self._e2
            p += float(x @ x)
            self._last_key = key
        self._p.append(p)
        k, n = self.k, self._n
        self._heads[self._t % k] = p[:k]
        self._t += 1
        if len(self._p) < k:
            return
        if self._d is None or self._since_refresh >= self.REFRESH:
            self._d = self._exact()
            self._since_refresh = 0
        else:
            old = self._p[0]  # P_(t-k)
            d = np.empty(n)
            np.add(self._d[:-1], p[k:k + n - 1], out=d[1:])  # (D + P_t) - P_(t-k), in place
            np.subtract(d[1:], old[:n - 1], out=d[1:])
            d[0] = self._heads_flat.take(self._diagonals[self._t % k]).sum()
            self._d = d
            self._since_refresh += 1
        if self.lookback > 1:
            self._past.append(self._d)

    def _sample(self, x: np.ndarray) -> np.ndarray:
        """Return the reading as the bank compares it: with its change weighted by `velocity`."""
        if self.velocity <= 0:
            return x
        x = np.array(x, dtype=float)  # a copy: the caller may reuse its array
        change = np.zeros_like(x) if self._last is None else x - self._last
        self._last = x
        return np.concatenate([x, self.velocity * change])

    def _exact(self) -> np.ndarray:
        recent = list(self._p)[-self.k:]
        return np.sum([q[i:i + self._n] for i, q in enumerate(recent)], axis=0)

    def nearest(self) -> tuple[int, float] | None:
        """Return the stretch nearest the last ``k`` readings and its distance (None before k).

        The distance is the mean over the ``k`` samples of the squared distance summed over all
        sensors.
        """
        if self._d is None:
            return None
        d = self._d.copy()
        d[self._invalid_at] = np.inf
        row = int(d.argmin())
        return row, max(float(d[row]), 0.0) / self.k

    def share(self, level: float) -> float:
        """Return the share of counted stretches with a mean distance of at most `level`.

        The counted stretches are the valid ones, or with a ``share_margin`` (`of`) those of them
        that far from their exemplar's ends. 0 before ``k`` readings and when none is counted.
        """
        if self._d is None or not self._shared.size:
            return 0.0
        return float(np.mean(self._d[self._shared] / self.k <= level))

    def _closed(self, m: int) -> np.ndarray:
        """Return the starts ``o`` of stretches that cannot grow back to ``m k`` in their exemplar.

        Indices, a superset of those of any shorter ``m`` (few: the exemplars' first samples).
        """
        if m not in self._closed_for:
            o = np.arange(self._n)
            self._closed_for[m] = np.flatnonzero(self._invalid
                                                 | (o - (m - 1) * self.k < self._begins))
        return self._closed_for[m]

    def nearest_over(self, m: int) -> float | None:
        """Return the least mean distance of the last ``m k`` readings to any stretch (or None).

        The stretches are those of `nearest` grown back by ``(m - 1) k`` samples within their
        exemplar: ``sum_j D_(t-jk)[o - jk]``, ``j < m``, from the kept distances of past steps.
        None before ``m k`` readings, or when no exemplar holds a stretch that long.

        Raises
        ------
        ValueError
            If `m` is not an integer from 1 to the bank's ``lookback``.
        """
        if (isinstance(m, bool) or not isinstance(m, (int, np.integer))
                or not 1 <= m <= self.lookback):
            raise ValueError(f"m must be an integer from 1 to {self.lookback}, got {m!r}")
        if m == 1:
            found = self.nearest()
            return None if found is None else found[1]
        k, past = self.k, self._past
        if len(past) < (m - 1) * k + 1:
            return None
        # the sums over j < m, grown from those of a shorter m asked for at this step
        # (recognise asks for 2, then 4); closed starts are set to inf, which stays inf as m
        # grows since a longer m closes at least the same starts
        if self._sums is not None and self._sums[0] == self._t and self._sums[1] <= m:
            _, have, total = self._sums
        else:
            have, total = 1, past[-1].copy()
        for j in range(have, m):
            total[j * k:] += past[-1 - j * k][:-j * k]
        total[self._closed(m)] = np.inf
        self._sums = (self._t, m, total)
        best = float(total.min())
        return max(best, 0.0) / (m * k) if np.isfinite(best) else None


def _with_velocity(sensors: np.ndarray, velocity: float) -> np.ndarray:
    """Return ``sensors`` (L, n), or with ``velocity > 0`` ``[sensors, velocity Δsensors]``.

    ``Δ`` is the change since the sample before, 0 at the first.
    """
    if velocity <= 0:
        return sensors
    change = np.zeros_like(sensors)
    change[1:] = np.diff(sensors, axis=0)
    return np.concatenate([sensors, velocity * change], axis=1)
