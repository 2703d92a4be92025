"""The errors smcl raises. Each says what was wrong and why it matters."""


#: Largest magnitude accepted in a sample: the learner squares and multiplies values, and
#: anything near 1e155 overflows to inf in a square.
MAX_ABS = 1e100


class SmclError(Exception):
    """Base class of every error smcl raises on purpose."""


class ConfigError(SmclError, ValueError):
    """A configuration that cannot work, raised at construction, never mid-run."""


class InputError(SmclError, ValueError):
    """A sample or an array the learner cannot use (wrong shape, NaN, inf, wrong dtype).

    The object that raised it is left exactly as it was before the call.
    """


def check_vector(x, size: int, *, what: str = "sample"):
    """Return `x` as a float64 vector of length `size`, or raise `InputError`.

    Parameters
    ----------
    x : array_like
        One sensorimotor vector.
    size : int
        The expected number of values.
    what : str
        How to name `x` in the error message.

    Returns
    -------
    numpy.ndarray
        A new float64 array of shape ``(size,)``.
    """
    import numpy as np

    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (size,) and size:
        # the common case (a float vector of the right length) in two passes: NaN fails the
        # comparison, inf and huge values exceed it, and all of them take the full checks
        arr = x.copy()
        if float(np.abs(arr).max()) <= MAX_ABS:
            return arr
    return _checked_vector(x, size, what)


def _checked_vector(x, size: int, what: str):
    """`check_vector` without its fast path: every check, in turn, with its own message."""
    import numpy as np

    try:
        arr = np.asarray(x)
    except Exception as exc:  # ragged lists and the like
        raise InputError(f"{what} could not be read as a numeric array: {exc}") from None
    if arr.dtype.kind not in "biuf":
        raise InputError(f"{what} must be numeric, got dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=True).reshape(-1) if arr.ndim <= 1 else arr
    if arr.ndim != 1 or arr.shape[0] != size:
        raise InputError(f"{what} must have {size} values, got shape {np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        bad = [int(i) for i in np.flatnonzero(~np.isfinite(arr))]
        raise InputError(f"{what} has non-finite values (NaN or inf) at positions {bad}")
    if arr.size and np.max(np.abs(arr)) > MAX_ABS:
        first = int(np.flatnonzero(np.abs(arr) > MAX_ABS)[0])
        raise InputError(f"{what} has a value of magnitude above {MAX_ABS:g} at position "
                         f"{(first,)}: its square would overflow")
    return arr


def check_matrix(X, width: int, *, what: str = "stream"):
    """Return `X` as a float64 array of shape ``(T, width)``, or raise `InputError`.

    Parameters
    ----------
    X : array_like
        A multidimensional time series, one row per sample.
    width : int
        The expected number of columns.
    what : str
        How to name `X` in the error message.

    Returns
    -------
    numpy.ndarray
        A float64 array of shape ``(T, width)`` (a copy when a conversion was needed).
    """
    import numpy as np

    try:
        arr = np.asarray(X)
    except Exception as exc:
        raise InputError(f"{what} could not be read as a numeric array: {exc}") from None
    if arr.dtype.kind not in "biuf":
        raise InputError(f"{what} must be numeric, got dtype {arr.dtype}")
    if arr.ndim == 1 and width == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InputError(f"{what} must have shape (T, {width}), got {arr.shape}")
    arr = arr.astype(np.float64, copy=False)
    finite = np.isfinite(arr)
    if not finite.all():
        row, col = np.argwhere(~finite)[0]
        raise InputError(
            f"{what} has non-finite values (NaN or inf); first at row {int(row)}, column {int(col)}"
        )
    if arr.size and np.max(np.abs(arr)) > MAX_ABS:
        row, col = np.argwhere(np.abs(arr) > MAX_ABS)[0]
        raise InputError(f"{what} has a value of magnitude above {MAX_ABS:g} at position "
                         f"{(int(row), int(col))}: its square would overflow")
    return arr
