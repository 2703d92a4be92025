"""The learner's configuration: one dataclass holding every parameter, with the paper's defaults.

Parameters the paper gives (L_min, L_max, M, zeta, alpha, |W|, |SM|, |LM|) default to its values;
the ones it leaves out (n_min, T_c, w_c, the t-test level, ...) default to our documented choices
(see ``docs/deviations.md``). Derived values (``w_hat``, the Hankel window) are properties so that
they can never disagree with the fields they come from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from smcl.errors import ConfigError

# the rules of ``LearnerConfig.explained``, the default first
EXPLAINED_RULES = ("stretch", "dimensions", "none")
SPLIT_MU_RULES = ("center", "pairs")  # how a split's new concept takes its mu (smcl.split)


@dataclass(frozen=True)
class LearnerConfig:
    """Every parameter of the concept learner.

    Parameters
    ----------
    n_sensors, n_motors : int
        Sizes of the two parts of a sensorimotor vector ``[sensors..., motors...]``.
    l_min : int
        Shortest concept, in samples (paper: 120, six seconds at 20 Hz).
    l_max : int or None
        Longest concept, in samples; None means ``10 * l_min`` (paper).
    zeta : float
        Motif extension tolerance (paper: 0.2): a seed pair is extended while its mean distance
        stays below ``zeta * (d_x - d_n) + d_n``.
    alpha : float or None
        Seed length as a fraction of ``l_min``; None means ``alpha = zeta`` (paper), so
        ``w_hat = alpha * l_min = 24``.
    working_memory_size, short_term_size : int
        Capacities of W (paper: 10) and SM (paper: 2 |W| = 20).
    long_term_size : int or None
        Capacity of LM; None is unbounded (paper).
    n_min : int
        A short-term concept moves to long-term memory once its instance count exceeds this
        (Algorithm 1, line 10). Not given by the paper.
    match_level : float
        Significance level of the one-sided t-test of pattern matching: a concept matches when
        H0 "mean distance <= stored mu" is *not* rejected at this level. The paper gives no
        level; 0.2 (default) rather than the customary 0.05 makes a match need stronger
        evidence, so fewer instances of another type are taken into a concept: in the full
        protocol (seed 0) 67.2 % recognition against 64.1 % at 0.05 (docs/experiment.md).
    match_stretches : tuple of float
        Pattern matching also tries each concept's center resampled by these relative time
        stretches and tests the best: ``(-0.1, -0.05, 0.0, 0.05, 0.1)`` (default) tolerates the
        ±10 % speed differences of repeated interactions; ``(0.0,)`` is the paper's matching.
    match_ties : str
        When several concepts of a memory pass the test (the paper is silent): ``"best"`` matches
        the one with the lowest distance relative to its mu; ``"unique"`` (the paper's "for only one
        concept", literally) matches none.
    count_repeats : bool
        False (default): a match that overlaps by a quarter or more an instance that a concept (this
        one or another) already holds (the same stretch seen again from a nearby change point)
        is reported but does not update the concept. True: every match updates (the paper's
        literal Algorithm 1).
    flat_tol : float
        Motif discovery: a ŵ-long subsequence whose standard deviation is at most this fraction
        of its dimension's over the window is flat (trivial): it cannot seed a motif, and flat
        ends of an extended pair are trimmed. 0 keeps only exactly constant stretches out.
    trivial : str
        Motif discovery: which flat subsequences are trivial. ``"rest"`` (default): only those
        at their dimension's rest level (the value it holds exactly most often in the window: a
        silent sensor, the cruising command); a surface followed at a steady distance is not
        trivial. ``"flat"``: all of them (the robot's wall following is then ~90 % trivial).
    locality : str
        ``"change"`` (default): a match must overlap the ``2 ŵ`` samples around the change
        point and a CMD seed must start within ``L_min`` of it, so that the change point is
        explained by the pattern found there (a window of 2 L_max samples holds about eight
        interactions when they come every 15 s). ``"window"`` (the paper's): a concept matches
        anywhere in the window's ``2 L_max`` samples and CMD seeds anywhere in it.
    memory_order : str
        ``"joint"`` (default): when both memories have a match, the one with the lower distance
        relative to its mu wins, so a loose long-term concept cannot take every instance of a
        tighter short-term one. ``"long_first"`` (Algorithm 1, lines 5-8): SM is tested only
        when no long-term concept matched.
    explained : str
        Which known concepts *explain* a stretch of the stream, so that a new motif one of whose
        instances overlaps one of their instances (by a quarter or more) does not become a
        concept (the paper is silent). ``"stretch"`` (default): any concept. ``"dimensions"``:
        only a concept that holds every moving dimension of the motif, so that a motif that
        adds dimensions a known concept lacks over the same stretch is a new pattern there:
        a corner's turn shows in the front sensors and the left wheel that the wall-following
        concept over the side sensor and the right wheel does not hold.
        ``"none"`` (the paper's: Algorithm 2 keeps every motif it finds): no concept does (two
        motifs of one CMD call over the same stretch still make one concept).
    complete_motor : bool
        False (default, the paper's): a sensorimotor concept holds the dimensions that passed
        CMD's test (and the constant motor dimensions). True: it holds every motor dimension,
        so that it is matched on the whole motor command it would replay.
    cmd_all_windows : bool
        False (default): CMD stops at the first window of W that yields a sensorimotor motif.
        True: CMD compares with every window of W and adds a concept for each (Algorithm 2).
    extension : str
        CMD's extension test (Algorithm 2, line 12). ``"frontier"``: the ŵ-long
        subsequences at the growing end must stay below ``zeta (d_x - d_n) + d_n``.
        ``"frontier_gap"`` (default): the same, but the frontier may stay above the threshold
        for up to ŵ steps in a row (the pair ends at its last agreeing step before a longer
        run). ``"mean"``
        (the paper's words): the mean distance of the whole extended pair must.
        ``"mean_flat"``: ``"mean"``, and more than ŵ steps trivial in both windows end the
        extension (as they do with ``"frontier"``).
    combine : str
        CMD's AND across dimensions (line 19). ``"verify"`` (default): each one-dimensional motif
        anchors a time frame that every dimension agreeing there joins. ``"intersect"``:
        one-dimensional motifs from their own seeds are grouped over their common range.
    max_seeds : int
        Seeds tried per dimension, best first, until one extends to l_min. 1 (default) is the
        paper's: the argmin only.
    cmd_metric : str
        The distance CMD's threshold ``zeta (d_x - d_n) + d_n`` is taken in. ``"euclidean"``
        (default): the root of the mean point-wise distance, as in the motif-discovery literature
        the algorithm comes from (Catalano et al.). ``"squared"``: the mean point-wise distance
        itself (the paper's definition of point-wise distance); with zeta = 0.2 it admits pairs
        about five times as far apart.
    scale_quantile : float
        Which distance is CMD's ``d_x`` in the threshold ``zeta (d_x - d_n) + d_n``, per
        dimension: the ``q``-quantile of the distances of all pairs of ŵ-long subsequences of the
        two windows, estimated on a fixed 64 x 64 lattice of pairs. 1.0 is the paper's: the
        maximum (exact, from the kernel). Default 0.97: on the robot's stream the maximum comes
        from the few pairs where one side spins in place at full speed or faces a wall head on,
        which sets a threshold that admits every type of surface; docs/learner.md has the
        measured effect.
    exemplars : int
        Ours: how many of a concept's instances it keeps as they were in the stream (the newest;
        ``Concept.exemplars``), over all dimensions and with ``exemplar_margin`` samples of context
        each side, for its behavior to recognise with (``ConceptBehaviorConfig.model``). 0 keeps
        none (the paper's concept is its statistics only). Default 16.
    exemplar_margin : int
        Samples of context kept before and after each exemplar (as far as its window reaches).
        Default 50 (2.5 s): measured best of 0-100 on recorded streams (docs/experiment.md).
    exemplar_level : float
        A matched instance becomes an exemplar only if its t-test p-value is at least this (the
        two instances of a discovery always do). Default 0.0: every accepted match; a higher
        level keeps only the confident ones.
    grow : bool
        Ours: a concept grows past its ends where its recent instances go on agreeing
        (`smcl.growth`), so that one cut-short instance at discovery does not leave it a part of
        its pattern for good. False: the paper's extent, fixed at discovery. docs/learner.md
        has the measured effect.
    grow_margin : int
        Samples of context kept each side of each recent instance for growth, over the concept's
        dimensions; also the most a concept grows at one match. Default 300 (15 s).
    grow_instances : int
        How many recent instances keep such a context. Default 16.
    grow_min : int
        Instances needed before a concept grows. Default 5.
    grow_agree : float
        Share of the kept instances that must agree at a step outwards. Default 0.5.
    grow_cap : float or None
        A concept grows to at most this many times the length it was found with. Default 2:
        without it, concepts grew across two back-to-back encounters (docs/learner.md). None:
        only ``l_max`` bounds it.
    grow_tolerance : float
        An instance agrees with the instances' consensus while its mean point-wise distance to
        it over ŵ samples stays below this many times the concept's ``mu``. Default 2.
    split : bool
        Ours: after a match, a concept whose exemplars fall into some that move on a sensor it
        does not hold and some that stay still there becomes two concepts, both holding that
        sensor (`smcl.split`): a wall-following concept that took in turns into the next wall
        (the front sensors light up) and stretches along one wall (they stay dark) is two
        patterns. False (default): the paper's concepts never split. docs/learner.md has the
        measured effect.
    split_min : int
        Exemplars needed on each side of a split. Default 3 (2 split seed 0's concepts into
        fragments: docs/learner.md).
    split_active, split_still : float
        A sensor moves in an instance when its range over the instance is at least
        ``split_active`` (default 0.1) and stays still when it is at most ``split_still``
        (default 0.02); in between it decides nothing.
    split_depth : int or None
        A concept that this many splits made (its own and its ancestors') splits no more.
        None: no limit.
    split_mu : {"center", "pairs"}
        How a split's new concept takes its ``mu`` and ``sigma``: ``"center"`` (default since
        session 25) from its instances' distances to its center, as accommodation keeps them;
        ``"pairs"`` (sessions 18-24) from their pairwise distances, as a discovery's
        (`smcl.split`; docs/learner.md has both measured).
    hankel_window : int or None
        Length w of each Hankel column (Algorithm 1's M); None means ``l_min // 10`` (paper: 12).
    hankel_columns : int or None
        Number n of Hankel columns; None means equal to ``hankel_window``.
    hankel_gap : int
        Samples g skipped between the past and the future Hankel matrices.
    robust_power : float
        Exponent p of the RSST's robust weighting: ``"paper"`` multiplies the angle score by
        ``|mu_A - mu_B|**p``; ``"smcl"`` maps the level and spread statistics through
        ``z**p / (1 + z**p)``.
    change_threshold : float
        T_c: a change is announced when the aggregated score exceeds it in any dimension.
    change_window : int
        w_c: number of samples the change score is aggregated (averaged) over.
    refractory : int or None
        After an announcement, no new one for this many samples; None means ``l_min // 2``.
    score_decay : float
        Per-sample decay of the running maximum that normalises RSST scores causally into [0, 1].
    silence_energy : float
        A Hankel window whose mean square is at most this is "silent" (a sensor that sees nothing):
        it spans no direction, and a sample whose past and future windows are both silent scores
        0. A window whose variance is at most this is "flat": its subspace is the constant vector.
    rsst_variant : str
        ``"smcl"`` (default, measured in ``docs/change_point.md``): mean-centred Hankel windows,
        the rank at the largest gap of the log-eigenvalues (at most ``w // 2``), a symmetric
        subspace angle weighted by how far the kept subspace stands above the noise, combined by
        max with a trend-corrected level statistic and a spread statistic. ``"paper"``: the
        paper's reading (raw Hankel windows, the largest gap of the eigenvalues, the future's
        directions against the past subspace, weighted by ``|mean difference|**p`` and divided
        by a running maximum decaying by ``score_decay`` per sample).
    noise_floor : float
        ``"smcl"`` only: fluctuations of about this size (signal units) count as noise; it is
        added to every spread that standardises a level or spread change.
    level_scale, spread_scale : float
        ``"smcl"`` only: the standardised level change and the log spread ratio that score 0.5.
    peak_window : int
        Once the aggregated score first exceeds T_c, the announcer follows it until it has not
        risen for this many samples (at most ``2 * peak_window`` samples in all) and announces
        the change at its peak.
    shape_stride : int
        The Hankel subspaces (one eigen-decomposition per window and dimension, the costly part)
        are computed for every ``shape_stride``-th window only; the windows in between take the
        subspace of the last computed one (level and spread statistics stay exact for every
        sample). 1 is the exact transform; 4 (default) detects the same changes in our
        measurements (``docs/change_point.md``) at a quarter of the cost.
    stream_block : int
        The streaming RSST analyses the windows of ``stream_block`` samples at once (one stacked
        computation instead of one per sample, several times faster); its lag grows by
        ``stream_block - 1`` samples. 1 scores every sample as it arrives.
    """

    n_sensors: int = 8
    n_motors: int = 2
    # --- concepts and memories (paper values where the paper gives them)
    l_min: int = 120
    l_max: int | None = None
    zeta: float = 0.2
    alpha: float | None = None
    working_memory_size: int = 10
    short_term_size: int = 20
    long_term_size: int | None = None
    n_min: int = 3
    match_level: float = 0.2
    match_stretches: tuple[float, ...] = (-0.1, -0.05, 0.0, 0.05, 0.1)
    match_ties: str = "best"
    count_repeats: bool = False
    flat_tol: float = 0.1
    trivial: str = "rest"
    locality: str = "change"
    complete_motor: bool = False
    memory_order: str = "joint"
    explained: str = "stretch"
    cmd_all_windows: bool = False
    extension: str = "frontier_gap"
    combine: str = "verify"
    max_seeds: int = 1
    cmd_metric: str = "euclidean"
    scale_quantile: float = 0.97
    exemplars: int = 16
    exemplar_margin: int = 50
    exemplar_level: float = 0.0
    grow: bool = True
    grow_margin: int = 300
    grow_instances: int = 16
    grow_min: int = 5
    grow_agree: float = 0.5
    grow_tolerance: float = 2.0
    grow_cap: float | None = 2.0
    split: bool = False
    split_min: int = 3
    split_active: float = 0.1
    split_still: float = 0.02
    split_depth: int | None = None
    split_mu: str = "center"
    # --- change point discovery (RSST)
    hankel_window: int | None = None
    hankel_columns: int | None = None
    hankel_gap: int = 0
    robust_power: float = 1.5
    change_threshold: float = 0.5
    change_window: int = 5
    refractory: int | None = None
    score_decay: float = 0.999
    silence_energy: float = 1e-8
    rsst_variant: str = "smcl"
    noise_floor: float = 0.05
    level_scale: float = 0.5
    spread_scale: float = 0.65
    peak_window: int = 24
    shape_stride: int = 4
    stream_block: int = 32
    # names of the derived fields that were left to their defaults (filled in __post_init__)
    _derived: frozenset[str] = field(default=frozenset(), repr=False, compare=False)

    def __post_init__(self) -> None:
        """Fill derived defaults and reject configurations that cannot work."""
        object.__setattr__(
            self, "_derived", frozenset(n for n in _DERIVED if getattr(self, n) is None)
        )
        if self.l_max is None:
            object.__setattr__(self, "l_max", 10 * self.l_min if _is_int(self.l_min) else None)
        if self.alpha is None:
            object.__setattr__(self, "alpha", self.zeta)
        if self.hankel_window is None and _is_int(self.l_min):
            object.__setattr__(self, "hankel_window", max(2, self.l_min // 10))
        if self.hankel_columns is None:
            object.__setattr__(self, "hankel_columns", self.hankel_window)
        if self.refractory is None and _is_int(self.l_min):
            object.__setattr__(self, "refractory", max(1, self.l_min // 2))
        self._validate()

    # ------------------------------------------------------------------ derived values
    @property
    def n_dims(self) -> int:
        """Dimensionality of the sensorimotor vector, ``n_sensors + n_motors``."""
        return self.n_sensors + self.n_motors

    @property
    def w_hat(self) -> int:
        """Seed subsequence length of motif discovery, ``round(alpha * l_min)`` (paper: 24)."""
        return max(2, int(round(self.alpha * self.l_min)))

    @property
    def window_length(self) -> int:
        """Length of the window cut around a change point, ``2 * l_max`` (Algorithm 1, line 4)."""
        return 2 * self.l_max

    @property
    def sensor_dims(self) -> tuple[int, ...]:
        """Column indices of the sensors in a sensorimotor vector."""
        return tuple(range(self.n_sensors))

    @property
    def motor_dims(self) -> tuple[int, ...]:
        """Column indices of the motor commands in a sensorimotor vector."""
        return tuple(range(self.n_sensors, self.n_dims))

    def with_(self, **changes) -> LearnerConfig:
        """Return a copy with some fields changed (validated again).

        Derived fields left at their defaults are recomputed from the new values.
        """
        unknown = set(changes) - {f.name for f in fields(self)} | ({"_derived"} & set(changes))
        if unknown:
            raise ConfigError(f"LearnerConfig has no parameter(s) {sorted(unknown)}")
        reset = {name: None for name in self._derived if name not in changes}
        return replace(self, **reset, **changes)

    # ------------------------------------------------------------------ validation
    def _validate(self) -> None:
        ints = {
            "n_sensors": 0, "n_motors": 0, "l_min": 2, "l_max": 2, "working_memory_size": 1,
            "short_term_size": 1, "n_min": 1, "hankel_window": 2, "hankel_columns": 1,
            "hankel_gap": 0, "change_window": 1, "refractory": 0, "peak_window": 1,
            "shape_stride": 1, "stream_block": 1,
        }
        for name, low in ints.items():
            value = getattr(self, name)
            if not _is_int(value):
                raise ConfigError(f"{name} must be an integer, got {value!r}")
            if value < low:
                raise ConfigError(f"{name} must be at least {low}, got {value}")
        if self.n_sensors + self.n_motors < 1:
            raise ConfigError("n_sensors + n_motors must be at least 1")
        if self.long_term_size is not None and (
            not _is_int(self.long_term_size) or self.long_term_size < 1
        ):
            raise ConfigError(
                f"long_term_size must be None (unbounded) or an integer >= 1, "
                f"got {self.long_term_size!r}"
            )
        for name in ("zeta", "alpha", "match_level", "robust_power", "change_threshold",
                     "score_decay", "silence_energy"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"{name} must be a finite number, got {value!r}")
        if not 0 < self.zeta <= 1:
            raise ConfigError(f"zeta must lie in (0, 1], got {self.zeta}")
        if not 0 < self.alpha < 1:
            raise ConfigError(f"alpha must lie in (0, 1), got {self.alpha}")
        if self.l_min <= self.w_hat:
            raise ConfigError(
                f"l_min must exceed w_hat = alpha*l_min = {self.w_hat}, got l_min = {self.l_min}: "
                "motif discovery extends w_hat-long seeds up to l_min"
            )
        if self.l_max < self.l_min:
            raise ConfigError(f"l_max ({self.l_max}) must be at least l_min ({self.l_min})")
        if self.l_max > _MAX_L:
            raise ConfigError(
                f"l_max = {self.l_max} (l_min = {self.l_min}) is beyond what the learner can "
                f"hold: it buffers windows of 2 l_max samples; at most l_max = {_MAX_L} "
                "(about 14 hours at 20 Hz)"
            )
        if not 0 < self.match_level < 1:
            raise ConfigError(f"match_level must lie in (0, 1), got {self.match_level}")
        stretches = self.match_stretches
        if (not isinstance(stretches, tuple) or not stretches
                or not all(isinstance(v, (int, float)) and math.isfinite(v) and -0.5 < v < 1
                           for v in stretches)):
            raise ConfigError(
                "match_stretches must be a non-empty tuple of numbers in (-0.5, 1), "
                f"got {stretches!r}"
            )
        if self.match_ties not in ("best", "unique"):
            raise ConfigError(f"match_ties must be 'best' or 'unique', got {self.match_ties!r}")
        if not isinstance(self.flat_tol, (int, float)) or not 0 <= self.flat_tol < 1:
            raise ConfigError(f"flat_tol must be a number in [0, 1), got {self.flat_tol!r}")
        if self.memory_order not in ("long_first", "joint"):
            raise ConfigError(
                f"memory_order must be 'long_first' or 'joint', got {self.memory_order!r}"
            )
        if self.explained not in EXPLAINED_RULES:
            rules = ", ".join(map(repr, EXPLAINED_RULES[:-1])) + f" or {EXPLAINED_RULES[-1]!r}"
            raise ConfigError(f"explained must be {rules}, got {self.explained!r}")
        if self.locality not in ("window", "change"):
            raise ConfigError(f"locality must be 'window' or 'change', got {self.locality!r}")
        if self.trivial not in ("flat", "rest"):
            raise ConfigError(f"trivial must be 'flat' or 'rest', got {self.trivial!r}")
        if self.extension not in ("frontier", "frontier_gap", "mean", "mean_flat"):
            raise ConfigError(
                "extension must be 'frontier', 'frontier_gap', 'mean' or 'mean_flat', got "
                f"{self.extension!r}"
            )
        if self.combine not in ("verify", "intersect"):
            raise ConfigError(f"combine must be 'verify' or 'intersect', got {self.combine!r}")
        if self.cmd_metric not in ("euclidean", "squared"):
            raise ConfigError(
                f"cmd_metric must be 'euclidean' or 'squared', got {self.cmd_metric!r}"
            )
        if not (isinstance(self.scale_quantile, (int, float)) and 0 < self.scale_quantile <= 1):
            raise ConfigError(
                f"scale_quantile must be a number in (0, 1], got {self.scale_quantile!r}"
            )
        for name in ("exemplars", "exemplar_margin"):
            if not _is_int(getattr(self, name)) or getattr(self, name) < 0:
                raise ConfigError(f"{name} must be an integer >= 0, got {getattr(self, name)!r}")
        if not isinstance(self.grow, bool):
            raise ConfigError(f"grow must be True or False, got {self.grow!r}")
        for name in ("grow_margin", "grow_instances", "grow_min"):
            if not _is_int(getattr(self, name)) or getattr(self, name) < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {getattr(self, name)!r}")
        if self.grow_cap is not None and not (
                isinstance(self.grow_cap, (int, float)) and not isinstance(self.grow_cap, bool)
                and math.isfinite(self.grow_cap) and self.grow_cap >= 1):
            raise ConfigError(f"grow_cap must be a number >= 1 or None, got {self.grow_cap!r}")
        if not (isinstance(self.grow_agree, (int, float)) and 0 < self.grow_agree <= 1):
            raise ConfigError(f"grow_agree must be a number in (0, 1], got {self.grow_agree!r}")
        if not (isinstance(self.grow_tolerance, (int, float)) and math.isfinite(self.grow_tolerance)
                and self.grow_tolerance > 0):
            raise ConfigError(
                f"grow_tolerance must be a positive number, got {self.grow_tolerance!r}"
            )
        if not isinstance(self.split, bool):
            raise ConfigError(f"split must be True or False, got {self.split!r}")
        if not _is_int(self.split_min) or self.split_min < 1:
            raise ConfigError(f"split_min must be an integer >= 1, got {self.split_min!r}")
        for name in ("split_active", "split_still"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.split_depth is not None and (not _is_int(self.split_depth)
                                             or self.split_depth < 1):
            raise ConfigError(
                f"split_depth must be an integer >= 1 or None, got {self.split_depth!r}"
            )
        if self.split_mu not in SPLIT_MU_RULES:
            raise ConfigError(f"split_mu must be one of {SPLIT_MU_RULES}, got {self.split_mu!r}")
        if not self.split_still < self.split_active:
            raise ConfigError(
                f"split_still ({self.split_still}) must be below split_active "
                f"({self.split_active})"
            )
        if not (isinstance(self.exemplar_level, (int, float)) and 0 <= self.exemplar_level <= 1):
            raise ConfigError(
                f"exemplar_level must be a number in [0, 1], got {self.exemplar_level!r}"
            )
        if not _is_int(self.max_seeds) or self.max_seeds < 1:
            raise ConfigError(f"max_seeds must be an integer >= 1, got {self.max_seeds!r}")
        for name in ("count_repeats", "cmd_all_windows", "complete_motor"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if not 0 < self.change_threshold < 1:
            raise ConfigError(
                f"change_threshold must lie in (0, 1) as scores do, got {self.change_threshold}"
            )
        if not 0 < self.score_decay <= 1:
            raise ConfigError(f"score_decay must lie in (0, 1], got {self.score_decay}")
        if self.robust_power <= 0:
            raise ConfigError(f"robust_power must be positive, got {self.robust_power}")
        if self.silence_energy < 0:
            raise ConfigError(f"silence_energy must be >= 0, got {self.silence_energy}")
        if self.rsst_variant not in ("smcl", "paper"):
            raise ConfigError(
                f"rsst_variant must be 'smcl' or 'paper', got {self.rsst_variant!r}"
            )
        for name in ("noise_floor", "level_scale", "spread_scale"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"{name} must be a finite number, got {value!r}")
        if self.noise_floor < 0:
            raise ConfigError(f"noise_floor must be >= 0, got {self.noise_floor}")
        if self.level_scale <= 0 or self.spread_scale <= 0:
            raise ConfigError(
                f"level_scale and spread_scale must be positive, got {self.level_scale} and "
                f"{self.spread_scale}"
            )


# Longest window half the learner accepts: 2 l_max samples are buffered and compared.
_MAX_L = 10**6

_DERIVED = ("l_max", "alpha", "hankel_window", "hankel_columns", "refractory")


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)
