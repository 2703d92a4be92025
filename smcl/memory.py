"""The learner's three memories (paper: Fig. 2, Algorithm 1).

- W, the working memory: up to ``|W|`` windows cut around change points that found no concept
  and no motif yet; candidates for concept membership. When full, the oldest leaves (line 16).
- SM, the short-term memory: up to ``|SM|`` concepts found by motif discovery, not yet seen often
  enough. When full, the lightest (smallest ``n``), then the oldest, leaves to make room (the
  paper gives the size but no rule).
- LM, the long-term memory: concepts seen more than ``n_min`` times; unbounded in the paper.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from smcl.concept import Concept

__all__ = ["ConceptMemory", "Window", "WorkingMemory"]


@dataclass(frozen=True, eq=False)
class Window:
    """A window ``s`` of the sensorimotor signal cut around a change point (Algorithm 1, line 4).

    The per-dimension facts motif discovery needs about it are computed once, when it is cut, and
    kept while it sits in W.

    Attributes
    ----------
    data : numpy.ndarray, shape (2 l_max, D)
        The samples.
    start : int
        Stream index of ``data[0]``.
    t : int
        The change point it is centred on.
    constant : numpy.ndarray of bool, shape (D,)
        Dimensions constant over the whole window: trivial, they take no part in discovery.
    flat : numpy.ndarray of bool, shape (D, 2 l_max - w_hat + 1)
        ``flat[k, i]``: the ``w_hat``-long subsequence of dimension k starting at i is flat (its
        standard deviation is at most ``flat_tol`` times the dimension's over the window). A flat
        subsequence cannot seed a motif, and flat stretches at a motif's ends are trimmed.
    sub_mean, sub_std : numpy.ndarray, shape (D, 2 l_max - w_hat + 1)
        Mean and standard deviation of every ``w_hat``-long subsequence.
    tables : dict
        What motif discovery made of this window while it sits in W (per dimension, a
        ``smcl.distance.MotifColumns``: the kernel's columns and what it learned of them
        against later windows, which overlap this one in the stream).
    """

    data: np.ndarray
    start: int
    t: int
    constant: np.ndarray
    flat: np.ndarray
    sub_mean: np.ndarray | None = None
    sub_std: np.ndarray | None = None
    tables: dict = field(default_factory=dict, repr=False)

    @property
    def stop(self) -> int:
        """Stream index one past ``data[-1]``."""
        return self.start + self.data.shape[0]

    @classmethod
    def cut(cls, data: np.ndarray, start: int, t: int, *, w_hat: int, flat_tol: float,
            trivial: str = "flat") -> Window:
        """Wrap `data` (copied) and compute its constant dimensions and trivial subsequences.

        Parameters
        ----------
        trivial : {"flat", "rest"}
            ``"flat"``: every flat ŵ-long subsequence is trivial. ``"rest"``: only a flat one at
            its dimension's rest level (the value it holds exactly most often in the window, e.g.
            a sensor's 0 when nothing is in range or the cruising command) is; a flat stretch at
            another level (a surface followed at a steady distance, a steady curve) is not.
            A dimension with no value repeated at least ŵ times has no rest level.
        """
        data = np.array(data, dtype=np.float64, copy=True)
        data.setflags(write=False)
        spread = data.std(axis=0)
        scale = np.abs(data).max(axis=0)
        constant = np.ptp(data, axis=0) <= 1e-12 * (1.0 + scale)
        sub_mean, sub_std = _sub_moments(data, w_hat)  # (D, n_sub)
        flat = sub_std <= flat_tol * spread[:, None]
        if trivial == "rest":
            flat &= _at_rest(data, sub_mean, w_hat, flat_tol * spread)
        flat[constant] = True
        return cls(data=data, start=int(start), t=int(t), constant=constant, flat=flat,
                   sub_mean=sub_mean, sub_std=sub_std)


def _sub_moments(data: np.ndarray, w_hat: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation of every ŵ-long subsequence of each column, ``(D, n_sub)``.

    The numbers of ``subs.mean(axis=2)`` and ``subs.std(axis=2)`` on ``subs =
    sliding_window_view(data, w_hat, axis=0)``, to the bit: numpy sums that view's last axis,
    which is not its inner loop, one term after another, and its ``std`` is the two-pass
    ``sqrt(sum((x - mean)^2) / n)``. Here the same additions run as ŵ whole-array steps over
    the shifted rows (about 2 ms a window instead of 10 ms of strided reductions), and the
    results keep the layout of the view's (transposed ``(n_sub, D)`` arrays). Tested against
    numpy's on noise, a large offset and stretches of zeros.
    """
    n = data.shape[0] - w_hat + 1
    total = data[:n] + 0.0  # numpy's sum starts at +0.0: a sum of -0.0s is +0.0
    for t in range(1, w_hat):
        total += data[t : t + n]
    mean = total / w_hat
    dev = data[:n] - mean
    sq = np.multiply(dev, dev, out=dev)
    for t in range(1, w_hat):
        dev = np.subtract(data[t : t + n], mean, out=total)
        sq += np.multiply(dev, dev, out=dev)
    return mean.T, np.sqrt(sq / w_hat).T


def _at_rest(data: np.ndarray, means: np.ndarray, w_hat: int, tol: np.ndarray) -> np.ndarray:
    """(D, n_sub): whether each ŵ-long subsequence's mean lies within `tol` of its rest level."""
    at_rest = np.zeros(means.shape, dtype=bool)
    for k in range(data.shape[1]):
        values, counts = np.unique(data[:, k], return_counts=True)
        best = int(np.argmax(counts))
        if counts[best] >= w_hat:
            at_rest[k] = np.abs(means[k] - values[best]) <= tol[k]
    return at_rest


class WorkingMemory:
    """W: a bounded FIFO of windows (Algorithm 1, lines 15-18)."""

    def __init__(self, capacity: int) -> None:
        self.capacity = int(capacity)
        self._windows: list[Window] = []

    def __len__(self) -> int:
        return len(self._windows)

    def __iter__(self) -> Iterator[Window]:
        return iter(list(self._windows))

    def __getitem__(self, i: int) -> Window:
        return self._windows[i]

    @property
    def full(self) -> bool:
        """Whether W holds ``capacity`` windows."""
        return len(self._windows) >= self.capacity

    def remove_oldest(self) -> Window:
        """Drop and return the oldest window (line 16)."""
        return self._windows.pop(0)

    def add(self, window: Window) -> None:
        """Append a window (line 18); the caller makes room first."""
        if self.full:
            raise OverflowError("working memory is full: remove the oldest window first")
        self._windows.append(window)

    def remove(self, window: Window) -> None:
        """Drop a given window."""
        self._windows.remove(window)

    def as_list(self) -> list[Window]:
        """Return the windows, oldest first (a copy)."""
        return list(self._windows)


class ConceptMemory:
    """SM or LM: a list of concepts, optionally bounded.

    Parameters
    ----------
    capacity : int or None
        Most concepts held; None is unbounded (the paper's LM).
    """

    def __init__(self, capacity: int | None) -> None:
        self.capacity = capacity
        self._concepts: list[Concept] = []

    def __len__(self) -> int:
        return len(self._concepts)

    def __iter__(self) -> Iterator[Concept]:
        return iter(list(self._concepts))

    def __contains__(self, concept: Concept) -> bool:
        return any(c is concept for c in self._concepts)

    @property
    def full(self) -> bool:
        """Whether the memory holds ``capacity`` concepts."""
        return self.capacity is not None and len(self._concepts) >= self.capacity

    def add(self, concept: Concept) -> Concept | None:
        """Add a concept, evicting the lightest, then oldest, if full; return the evicted one."""
        evicted = None
        if self.full:
            evicted = min(self._concepts, key=lambda c: (c.n, c.born, c.id))
            self._concepts.remove(evicted)
        self._concepts.append(concept)
        return evicted

    def remove(self, concept: Concept) -> None:
        """Remove a concept (Algorithm 1, line 12: ``SM <- SM - C_k``)."""
        self._concepts = [c for c in self._concepts if c is not concept]

    def as_list(self) -> list[Concept]:
        """Return the concepts in order of arrival (a copy)."""
        return list(self._concepts)
