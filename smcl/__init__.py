"""smcl: learning sensorimotor concepts without reinforcement.

An implementation of Mohammad & Nishida, "Learning Sensorimotor Concepts Without Reinforcement"
(AAAI Spring Symposium 2013). The learner depends on numpy and scipy only; it takes sensorimotor
vectors in and gives events and memories out.
"""

from smcl.behavior import Arbiter, Arbitration, Behavior
from smcl.concept import Concept
from smcl.config import LearnerConfig
from smcl.errors import ConfigError, InputError, SmclError
from smcl.events import (
    ChangePointEvent,
    Consolidation,
    Discovery,
    Eviction,
    FailedDiscovery,
    Growth,
    Match,
    Promotion,
    Split,
)
from smcl.learner import ConceptLearner

__all__ = [
    "Arbiter",
    "Arbitration",
    "Behavior",
    "ChangePointEvent",
    "Concept",
    "ConceptLearner",
    "ConfigError",
    "Consolidation",
    "Discovery",
    "Eviction",
    "FailedDiscovery",
    "Growth",
    "InputError",
    "LearnerConfig",
    "Match",
    "Promotion",
    "SmclError",
    "Split",
]
__version__ = "0.1.0"
