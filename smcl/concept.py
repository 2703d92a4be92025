"""Concepts and their update equations (paper: "Learning Concepts", "Pattern Matching").

A concept is the tuple ``{c, mu, sigma, n}``: ``c`` the mean time series of its instances, ``mu``
the mean of the point-wise distances between them, ``sigma`` their variance and ``n`` the number of
instances. Here a concept also records which dimensions of the sensorimotor vector it covers, its
kind, where every instance sits in the stream and, optionally, the instances themselves as the
robot lived them (``exemplars``, ours: see `Concept.add_exemplar`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from smcl.distance import _pointwise
from smcl.errors import InputError

__all__ = ["Accommodation", "Concept", "KINDS"]

KINDS = ("perceptual", "motor", "sensorimotor")


@dataclass(frozen=True)
class Accommodation:
    """What one accommodation (Eqs. 4-10) computed.

    Attributes
    ----------
    mu_bar : float
        Mean point-wise distance of the new instance to the center, Eq. 4.
    sigma_bar : float
        Variance of those distances, Eq. 5 (with its missing square).
    """

    mu_bar: float
    sigma_bar: float


@dataclass(eq=False)
class Concept:
    """A sensorimotor concept.

    Parameters
    ----------
    id : int
        Unique within a learner, in order of discovery.
    center : numpy.ndarray, shape (L, len(dims))
        ``c``: the mean of the instances, over the concept's own dimensions.
    dims : tuple of int
        Column indices of the sensorimotor vector that the concept covers (sorted).
    mu : float
        Mean point-wise distance between instances (and, after matches, of instances to ``c``).
    sigma : float
        Variance of point-wise distances (see `accommodate` for how it evolves).
    n : int
        Weight: the number of instances.
    kind : str
        ``"perceptual"``, ``"motor"`` or ``"sensorimotor"`` (only the last enter the memories).
    occurrences : list of (int, int)
        ``(start, stop)`` sample indices in the stream of every instance that built or matched it.
    born : int
        Sample index of the change point at which the concept was discovered.
    constant_dims : tuple of int
        Motor dimensions that were constant in both instances and were put back into ``center``
        (they take part in matching like the others).
    exemplars : list of numpy.ndarray, each (L_i, D)
        Ours, not the paper's: the most recent instances as they were in the stream, over *all*
        ``D`` dimensions of the sensorimotor vector and with a margin of context on each side
        (``LearnerConfig.exemplars`` / ``exemplar_margin``). The statistics ``{c, mu, sigma, n}``
        do not use them; a concept behavior may recognise with them (``model="exemplars"``,
        docs/experiment.md). Empty when the learner keeps none (the paper's concept).
    contexts : list of numpy.ndarray, each (L_i, len(dims))
        Ours: the same recent instances over the concept's own dimensions with
        ``LearnerConfig.grow_margin`` samples of context each side, for growth (`smcl.growth`).
        Empty unless the learner grows concepts.
    context_spans : list of (int, int)
        Where each instance sits in its context (grown with the concept).
    found_length : int
        The length the concept was found with (growth is capped by it); 0 when unknown.
    exemplar_starts : list of int
        Ours: the stream index of each exemplar's first row.
    exemplar_spans : list of (int, int)
        Ours: where each exemplar's instance sits in the stream, grown with the concept as its
        occurrences are (so an exemplar's instance may reach past the exemplar after growth).
        With `exemplar_starts` they say which rows of an exemplar are its instance, for
        `smcl.split`. Both are empty for a concept from before these fields (or kept without
        exemplars); then they are unknown and the concept never splits.
    """

    id: int
    center: np.ndarray
    dims: tuple[int, ...]
    mu: float
    sigma: float
    n: int
    kind: str = "sensorimotor"
    occurrences: list[tuple[int, int]] = field(default_factory=list)
    born: int = 0
    constant_dims: tuple[int, ...] = ()
    exemplars: list[np.ndarray] = field(default_factory=list, repr=False)
    contexts: list[np.ndarray] = field(default_factory=list, repr=False)
    context_spans: list[tuple[int, int]] = field(default_factory=list, repr=False)
    found_length: int = 0
    exemplar_starts: list[int] = field(default_factory=list, repr=False)
    exemplar_spans: list[tuple[int, int]] = field(default_factory=list, repr=False)
    splits: int = 0
    parent: int | None = None

    def __post_init__(self) -> None:
        """Normalise the fields' types (so that a concept loaded from disk is the same)."""
        self.center = np.asarray(self.center, dtype=np.float64).reshape(len(self.center), -1)
        self.dims = tuple(int(d) for d in self.dims)
        self.constant_dims = tuple(int(d) for d in self.constant_dims)
        self.occurrences = [(int(a), int(b)) for a, b in self.occurrences]
        self.mu = float(self.mu)
        self.sigma = float(self.sigma)
        self.n = int(self.n)
        self.found_length = int(self.found_length)
        self.splits = int(self.splits)
        self.parent = None if self.parent is None else int(self.parent)
        self.exemplars = [_as_rows(e) for e in self.exemplars]
        self.contexts = [_as_rows(e) for e in self.contexts]
        self.context_spans = [(int(a), int(b)) for a, b in self.context_spans]
        self.exemplar_starts = [int(a) for a in self.exemplar_starts]
        self.exemplar_spans = [(int(a), int(b)) for a, b in self.exemplar_spans]
        if len(self.exemplar_starts) != len(self.exemplar_spans) or (
            self.exemplar_spans and len(self.exemplar_spans) != len(self.exemplars)
        ):
            raise InputError(
                f"concept {self.id}: {len(self.exemplars)} exemplars, "
                f"{len(self.exemplar_starts)} exemplar starts and {len(self.exemplar_spans)} "
                "exemplar spans"
            )
        if len(self.context_spans) != len(self.contexts):
            raise InputError(
                f"concept {self.id}: {len(self.contexts)} contexts but "
                f"{len(self.context_spans)} context spans"
            )
        if self.center.shape[1] != len(self.dims):
            raise InputError(
                f"concept {self.id}: center has {self.center.shape[1]} columns for "
                f"{len(self.dims)} dims"
            )
        if self.kind not in KINDS:
            raise InputError(f"concept kind must be one of {KINDS}, got {self.kind!r}")

    def add_exemplar(self, segment, limit: int, *, start: int | None = None,
                     span: tuple[int, int] | None = None) -> None:
        """Keep `segment` (a ``(L, D)`` stretch of the stream) as an exemplar, the newest `limit`.

        Older exemplars beyond `limit` are forgotten first; ``limit = 0`` keeps none. `start` is
        the stream index of the segment's first row and `span` the instance's ``(start, stop)``
        in the stream; give both or neither. Without them the concept's exemplars lose their
        places (`exemplar_spans` empties), as a concept from before those fields has none.
        """
        if limit < 1:
            return
        seg = _as_rows(segment, copy=True)
        if (start is None) != (span is None):
            raise InputError("an exemplar's start and span come together")
        self.exemplars.append(seg)
        del self.exemplars[:-limit]
        if start is None or (self.exemplar_spans == [] and len(self.exemplars) > 1):
            self.exemplar_starts, self.exemplar_spans = [], []
            return
        self.exemplar_starts.append(int(start))
        self.exemplar_spans.append((int(span[0]), int(span[1])))
        del self.exemplar_starts[:-limit]
        del self.exemplar_spans[:-limit]

    def add_context(self, segment, span: tuple[int, int], limit: int) -> None:
        """Keep `segment` (``(L, len(dims))``) with its instance at `span`, the newest `limit`."""
        if limit < 1:
            return
        seg = _as_rows(segment, copy=True)
        i0, i1 = int(span[0]), int(span[1])
        if not 0 <= i0 < i1 <= seg.shape[0] or seg.shape[1] != len(self.dims):
            raise InputError(
                f"a context of shape {seg.shape} cannot hold an instance at {span} over "
                f"{len(self.dims)} dims"
            )
        self.contexts.append(seg)
        self.context_spans.append((i0, i1))
        del self.contexts[:-limit]
        del self.context_spans[:-limit]

    @property
    def length(self) -> int:
        """``|c|``, the number of samples of the center."""
        return int(self.center.shape[0])

    @classmethod
    def from_pair(
        cls,
        id: int,  # noqa: A002 - the paper's and the interface's name
        x: np.ndarray,
        y: np.ndarray,
        dims: tuple[int, ...],
        *,
        kind: str,
        occurrences: list[tuple[int, int]],
        born: int = 0,
        constant_dims: tuple[int, ...] = (),
    ) -> Concept:
        """Build a concept from the two instances of a motif.

        Parameters
        ----------
        id : int
            The new concept's id.
        x, y : numpy.ndarray, shape (L, len(dims))
            The two instances (``xs`` and ``mx`` of Algorithm 2).
        dims : tuple of int
            Their dimensions.
        kind : str
            The motif's kind.
        occurrences : list of (int, int)
            Where the two instances sit in the stream.
        born : int
            Sample index of the discovery.
        constant_dims : tuple of int
            Constant motor dimensions included in `dims`.

        Returns
        -------
        Concept
            ``{c, mu, sigma, 2}``.

        Notes
        -----
        Algorithm 2, lines 15-18: ``c = mean(xs, mx)``, ``mu = mean(d(xs, mx))``,
        ``sigma = variance(d(xs, mx))``, ``n = 2``.
        """
        x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
        y = np.asarray(y, dtype=np.float64).reshape(len(y), -1)
        if x.shape != y.shape:
            raise InputError(f"the two instances differ in shape: {x.shape} and {y.shape}")
        d = _pointwise(x, y)
        return cls(
            id=id,
            center=0.5 * (x + y),
            dims=tuple(dims),
            mu=float(d.mean()),
            sigma=float(d.var()),
            n=2,
            kind=kind,
            occurrences=list(occurrences),
            born=born,
            constant_dims=constant_dims,
            found_length=len(x),
        )

    def accommodate(self, instance, occurrence: tuple[int, int] | None = None) -> Accommodation:
        """Add a matched instance to the concept (Eqs. 4-10).

        Parameters
        ----------
        instance : array_like, shape (L, len(dims))
            The matching subsequence ``sm_j``, over the concept's dimensions.
        occurrence : (int, int), optional
            Where `instance` sits in the stream; appended to `occurrences`.

        Returns
        -------
        Accommodation
            The instance's ``mu_bar`` and ``sigma_bar``.

        Notes
        -----
        With ``d = d(sm_j, c_k)`` the point-wise distance of the instance to the center:

        - Eq. 4: ``mu_bar = mean(d)``.
        - Eq. 5: ``sigma_bar = mean((d - mu_bar)**2)``. The printed Eq. 5 lacks the square and is
          identically zero. As printed, Eq. 8 does not use it; it is returned for the record.
        - Eq. 6: the old mean is kept, ``mu_old = mu_k``.
        - Eq. 7: ``mu_k = (n_k mu_k + mu_bar) / (n_k + 1)``.
        - Eq. 8: ``sigma_k = (n_k sigma_k + (mu_bar - mu_old)(mu_bar - mu_k)) / (n_k + 1)``:
          Welford's online update of the population variance of the instances' ``mu_bar``.
        - Eq. 9: ``c_k = (n_k c_k + sm_j) / (n_k + 1)``: the running mean of the instances.
        - Eq. 10: ``n_k = n_k + 1``.
        """
        x = np.asarray(instance, dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        if x.shape != self.center.shape:
            raise InputError(
                f"instance has shape {x.shape}, concept {self.id} needs {self.center.shape}"
            )
        if not np.all(np.isfinite(x)):
            raise InputError("instance has non-finite values (NaN or inf)")
        d = _pointwise(x, self.center)
        n = self.n
        mu_bar = float(d.mean())  # Eq. 4
        sigma_bar = float(np.mean((d - mu_bar) ** 2))  # Eq. 5, square restored
        mu_old = self.mu  # Eq. 6
        self.mu = (n * self.mu + mu_bar) / (n + 1)  # Eq. 7
        self.sigma = (n * self.sigma + (mu_bar - mu_old) * (mu_bar - self.mu)) / (n + 1)  # Eq. 8
        self.center = (n * self.center + x) / (n + 1)  # Eq. 9
        self.n = n + 1  # Eq. 10
        if occurrence is not None:
            self.occurrences.append((int(occurrence[0]), int(occurrence[1])))
        return Accommodation(mu_bar=mu_bar, sigma_bar=sigma_bar)


def _as_rows(segment, copy: bool = False) -> np.ndarray:
    """Return `segment` as a finite float64 ``(L, D)`` array with L >= 1 (InputError otherwise)."""
    arr = np.array(segment, dtype=np.float64) if copy else np.asarray(segment, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] < 1:
        raise InputError(f"an exemplar must be a non-empty (L, D) array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError("an exemplar has non-finite values (NaN or inf)")
    return arr
