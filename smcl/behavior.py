"""The behavior architecture of the paper's experiment (L0EICA, winner takes all).

Robot software is an open-ended set of behaviors. Each has an *enable* port (is it running?) and an
*activation level*; it reads the sensors every step and proposes a motor command. The arbiter lets
the single enabled behavior with the highest activation drive the actuators; the others keep
running (their state advances every step) but their commands are dropped.

This module is robot-agnostic: a behavior sees a sensor vector and proposes a motor vector. The
concrete behaviors of the e-puck experiment (Wander, Avoid) live in ``app.behaviors``; concept
behaviors built from long-term memory live beside the learner.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from smcl.errors import ConfigError


class Behavior:
    """One process of the architecture: an enable flag, an activation level, a motor command.

    Subclasses override `step`, which is called once per control step while the behavior is
    enabled, and set ``self.activation`` and ``self.command`` there.

    Parameters
    ----------
    name : str
        A unique, human-readable name (used in logs and by the arbiter's result).
    n_motors : int
        Length of the motor command.
    activation : float
        Initial activation level.
    enabled : bool
        Initial state of the enable port.
    """

    def __init__(self, name: str, n_motors: int, *, activation: float = 0.0,
                 enabled: bool = True) -> None:
        if n_motors < 1:
            raise ConfigError(f"a behavior needs at least one motor, got n_motors={n_motors}")
        self.name = name
        self.n_motors = n_motors
        self.enabled = enabled
        self.activation = float(activation)
        self.command = np.zeros(n_motors)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Forget any per-episode state. The default keeps nothing."""

    def step(self, sensors: np.ndarray, t: float) -> None:
        """Read the sensors at time `t` (seconds) and update activation and command."""
        raise NotImplementedError

    def settle(self) -> None:
        """Revise the activation once every enabled behavior has stepped. Default: keep it.

        Called by the arbiter after it has stepped all of them and before it compares them, so
        that a behavior whose activation depends on another's (a part deferring to its whole,
        `smcl.concept_behavior.ConceptBehavior.defer_to`) reads that one's activation of this
        step, whatever their order.
        """

    def executed(self, command: np.ndarray) -> None:
        """Hear which motor command the arbiter sent this step (the winner's). Default: ignore.

        Every enabled behavior is told, winner or not, so that a behavior that predicts the
        motor stream (a concept behavior) can compare its prediction with what was done.
        """

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, activation={self.activation:.3f})"


@dataclass(frozen=True)
class Arbitration:
    """The result of one arbiter step.

    Attributes
    ----------
    command : numpy.ndarray
        The winner's motor command (a copy).
    winner : str
        The winning behavior's name.
    activations : dict[str, float]
        Activation of every enabled behavior at this step.
    """

    command: np.ndarray
    winner: str
    activations: dict[str, float]


class Arbiter:
    """Winner-takes-all action integration over a set of behaviors.

    Every enabled behavior is stepped every control step, in the order given, then settled
    (`Behavior.settle`); then the one with the highest activation drives the motors, and every
    enabled behavior hears which command that was (`Behavior.executed`). Ties go to the behavior
    listed first, so order the list by priority.

    Parameters
    ----------
    behaviors : sequence of Behavior
        The behaviors, all with the same number of motors.
    """

    def __init__(self, behaviors: Sequence[Behavior]) -> None:
        self.behaviors: list[Behavior] = []
        for b in behaviors:
            self.add(b)

    def add(self, behavior: Behavior) -> None:
        """Add a behavior (for instance a concept newly moved to long-term memory)."""
        if any(b.name == behavior.name for b in self.behaviors):
            raise ConfigError(f"a behavior named {behavior.name!r} is already in the arbiter")
        if self.behaviors and behavior.n_motors != self.behaviors[0].n_motors:
            raise ConfigError(
                f"behavior {behavior.name!r} drives {behavior.n_motors} motors, the others "
                f"{self.behaviors[0].n_motors}"
            )
        self.behaviors.append(behavior)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Reset every behavior."""
        for b in self.behaviors:
            b.reset(rng)

    def step(self, sensors: np.ndarray, t: float) -> Arbitration:
        """Step every enabled behavior and return the winner's command.

        Raises
        ------
        ConfigError
            If no behavior is enabled: the robot would have no command at all.
        """
        enabled = [b for b in self.behaviors if b.enabled]
        for b in enabled:
            b.step(sensors, t)
        for b in enabled:
            b.settle()
        best: Behavior | None = None
        activations: dict[str, float] = {}
        for b in enabled:
            activations[b.name] = b.activation
            if best is None or b.activation > best.activation:
                best = b
        if best is None:
            raise ConfigError("no behavior is enabled: the arbiter has no command to give")
        command = np.array(best.command, dtype=float)
        for b in self.behaviors:
            if b.enabled:
                b.executed(command)
        return Arbitration(command=command, winner=best.name, activations=activations)
