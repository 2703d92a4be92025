"""Recorded sensorimotor streams on disk: write a session's stream and its truth, read any.

A *stream* is a table of samples, one row per control step, whose columns are sensors or motors.
Two formats, chosen by the file's extension:

``.npz``
    A NumPy archive read with ``allow_pickle=False``. As written here: ``sm`` (float64,
    ``(T, n_sensors + n_motors)``, sensors first), ``columns`` (their names, a unicode array),
    ``n_sensors`` and ``hz`` (0-d), ``format`` (``"smcl-stream"``) and ``version``. Read: that
    layout, or ``sensors`` and ``motors`` arrays of the same length, or any single 2-D numeric
    array (its columns named by a ``columns`` array or by ``--sensors``/``--motors`` indices).
``.csv``
    Comma-separated, one header line of column names, then one line per sample. Lines starting
    with ``#`` are comments; ``# smcl-stream version=1 hz=20`` is the first line written here.

Which columns are sensors and which are motors is given by the caller (``sensors`` and
``motors``: lists of column names or 0-based indices, ``"a-b"`` ranges allowed), or else by the
names: ``s<i>``, ``sensor<i>``, ``ir<i>``, ``ps<i>`` are sensors; ``m<i>``, ``motor<i>``,
``motor_left``/``motor_right``, ``u<i>`` motors; ``t``, ``time``, ``step``, ``sim_time`` are
clocks and are skipped. Any other column without flags is an error that names it.

The ground truth of a simulated session (pose, the nearest thing's type, id and distance, the
winning behavior) goes to a separate file beside the stream, `truth_path` (``x.npz`` ->
``x.truth.npz``), so that a reader of the stream can never feed it to the learner.

Every problem with a file (missing, empty, ragged, non-numeric, NaN or inf, an unknown column)
raises `StreamFileError` naming the file, and where it applies the line and column. Writes are
atomic (a temporary file in the same folder, renamed over the target).
"""

from __future__ import annotations

import csv
import io
import os
import re
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smcl.errors import SmclError
from smcl.persistence import atomic_write

__all__ = [
    "FORMAT", "VERSION", "Stream", "StreamFileError", "StreamRecorder", "read_stream",
    "read_truth", "truth_path", "write_stream", "write_truth",
]

FORMAT = "smcl-stream"
VERSION = 1
SUFFIXES = (".npz", ".csv")

_SENSOR = re.compile(r"^(s|sensor|ir|ps)_?\d+$", re.IGNORECASE)
_MOTOR = re.compile(r"^(m|motor|u)_?\d+$|^motor_(left|right)$", re.IGNORECASE)
_CLOCK = {"t", "time", "step", "sim_time", "timestamp"}


class StreamFileError(SmclError, ValueError):
    """A stream file that cannot be read or written; the message names the file and the problem."""


@dataclass(frozen=True)
class Stream:
    """A sensorimotor stream read from a file.

    Attributes
    ----------
    X : numpy.ndarray
        ``(T, n_sensors + n_motors)`` float64, sensors first, every value finite.
    n_sensors, n_motors : int
        The layout of a row.
    columns : tuple of str
        The name of each column of `X`, in order.
    hz : float or None
        Samples per second, when the file says.
    path : pathlib.Path or None
        Where it was read from.
    skipped : tuple of str
        Columns of the file that are in neither part (clocks, or not selected by the flags).
    """

    X: np.ndarray
    n_sensors: int
    n_motors: int
    columns: tuple[str, ...]
    hz: float | None = None
    path: Path | None = None
    skipped: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.X.shape[0])


# ---------------------------------------------------------------------------------------------
# writing


def truth_path(path: str | os.PathLike) -> Path:
    """Return where the ground truth of the stream `path` goes: ``x.npz`` -> ``x.truth.npz``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.truth{path.suffix}")


def _format_of(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise StreamFileError(
            f"{path}: unknown stream format {suffix or '(no extension)'!r}; use .npz or .csv"
        )
    return suffix[1:]


def default_columns(n_sensors: int, n_motors: int) -> list[str]:
    """Return ``s0 .. s<n-1>, m0 .. m<k-1>``."""
    return [f"s{i}" for i in range(n_sensors)] + [f"m{i}" for i in range(n_motors)]


def write_stream(path: str | os.PathLike, X, *, n_sensors: int, hz: float | None = None,
                 columns: Sequence[str] | None = None) -> Path:
    """Write a sensorimotor stream to `path` (``.npz`` or ``.csv``), atomically.

    Parameters
    ----------
    path : path-like
        The target; its extension chooses the format.
    X : array_like
        ``(T, n_sensors + n_motors)`` finite numbers, sensors first.
    n_sensors : int
        How many of the leading columns are sensors.
    hz : float, optional
        Samples per second, stored beside the samples.
    columns : sequence of str, optional
        Column names; by default ``s0..``, ``m0..``.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    StreamFileError
        Unknown extension, or `X` is not a finite numeric 2-D array matching the layout.
    """
    path = Path(path)
    kind = _format_of(path)
    arr = np.asarray(X)
    if arr.dtype.kind not in "iuf" or arr.ndim != 2:
        raise StreamFileError(f"{path}: a stream must be a 2-D numeric array, got "
                              f"{arr.ndim}-D of dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if not 0 <= n_sensors <= arr.shape[1]:
        raise StreamFileError(f"{path}: n_sensors={n_sensors} for {arr.shape[1]} columns")
    if not np.isfinite(arr).all():
        row, col = np.argwhere(~np.isfinite(arr))[0]
        raise StreamFileError(f"{path}: non-finite value at row {row}, column {col}")
    names = list(columns) if columns is not None else default_columns(
        n_sensors, arr.shape[1] - n_sensors)
    if len(names) != arr.shape[1] or len(set(names)) != len(names):
        raise StreamFileError(f"{path}: need {arr.shape[1]} distinct column names, got {names}")
    if kind == "npz":
        buf = io.BytesIO()
        np.savez_compressed(buf, sm=arr, columns=np.array(names, dtype=str),
                            n_sensors=np.int64(n_sensors),
                            hz=np.float64(np.nan if hz is None else hz),
                            format=np.array(FORMAT), version=np.int64(VERSION))
        data = buf.getvalue()
    else:
        text = io.StringIO()
        text.write(f"# {FORMAT} version={VERSION}" + (f" hz={hz:g}" if hz else "") + "\n")
        text.write(",".join(names) + "\n")
        # 17 significant digits: every float64 reads back bit for bit
        np.savetxt(text, arr, fmt="%.17g", delimiter=",")
        data = text.getvalue().encode()
    return atomic_write(path, data)


def write_truth(path: str | os.PathLike, truth: dict[str, Any]) -> Path:
    """Write per-step ground truth (columns of equal length) to `path` (npz or CSV), atomically.

    Parameters
    ----------
    path : path-like
        Usually ``truth_path(stream_path)``.
    truth : dict of str to array_like
        One 1-D column per key (numbers or strings), all the same length.
    """
    path = Path(path)
    kind = _format_of(path)
    cols = {k: np.asarray(v) for k, v in truth.items()}
    lengths = {k: len(v) for k, v in cols.items()}
    if len(set(lengths.values())) > 1:
        raise StreamFileError(f"{path}: truth columns of different lengths {lengths}")
    if kind == "npz":
        buf = io.BytesIO()
        np.savez_compressed(buf, format=np.array(f"{FORMAT}-truth"),
                            version=np.int64(VERSION), **cols)
        data = buf.getvalue()
    else:
        text = io.StringIO()
        w = csv.writer(text, lineterminator="\n")
        w.writerow(cols)
        n = next(iter(lengths.values()), 0)
        for i in range(n):
            w.writerow([_cell(cols[k][i]) for k in cols])
        data = text.getvalue().encode()
    return atomic_write(path, data)


def _cell(value) -> str:
    return repr(float(value)) if isinstance(value, np.floating) else str(value)


# ---------------------------------------------------------------------------------------------
# reading


def read_stream(path: str | os.PathLike, *, sensors: Sequence[str | int] | str | None = None,
                motors: Sequence[str | int] | str | None = None) -> Stream:
    """Read a sensorimotor stream from an ``.npz`` or ``.csv`` file.

    Parameters
    ----------
    path : path-like
        The file; its extension chooses the format.
    sensors, motors : sequence of (str or int), or str, optional
        The columns that are sensors and motors: names, 0-based indices or ``"a-b"`` ranges of
        indices (a string is split at commas: ``"0-7"``, ``"ir0,ir1"``). Give both or neither;
        with neither, the column names decide (see the module docstring).

    Returns
    -------
    Stream

    Raises
    ------
    StreamFileError
        The file is missing, empty, ragged, not numeric, holds NaN or inf, has columns that are
        neither sensors nor motors, or the flags name columns it lacks.
    """
    path = Path(path)
    kind = _format_of(path)
    if not path.is_file():
        raise StreamFileError(f"{path}: no such stream file")
    if path.stat().st_size == 0:
        raise StreamFileError(f"{path}: the file is empty")
    if kind == "npz":
        names, table, hz, n_sensors = _read_npz(path)
    else:
        names, table, hz = _read_csv(path)
        n_sensors = None
    if table.shape[0] == 0:
        raise StreamFileError(f"{path}: no samples (only a header)")
    sens, mots, skipped = _select(path, names, n_sensors, sensors, motors)
    X = table[:, sens + mots]
    bad = ~np.isfinite(X)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        where = (f"line {_csv_line_of(path, int(row))} (sample {int(row)})" if kind == "csv"
                 else f"sample {int(row)}")
        raise StreamFileError(
            f"{path}: non-finite value ({X[row, col]}) at {where}, column "
            f"{names[(sens + mots)[col]]!r}; the learner needs finite numbers everywhere"
        )
    return Stream(X=np.ascontiguousarray(X), n_sensors=len(sens), n_motors=len(mots),
                  columns=tuple(names[i] for i in sens + mots), hz=hz, path=path,
                  skipped=tuple(skipped))


def _numeric(path: Path, name: str, arr: np.ndarray) -> np.ndarray:
    if arr.dtype.kind not in "iuf":
        what = {"c": "complex", "U": "text", "S": "bytes", "O": "objects", "b": "booleans",
                "M": "dates", "m": "durations", "V": "records"}.get(arr.dtype.kind, "")
        raise StreamFileError(f"{path}: array {name!r} holds {what or arr.dtype} "
                              f"(dtype {arr.dtype}); a stream needs real numbers")
    return arr.astype(np.float64, copy=False)


def _read_npz(path: Path) -> tuple[list[str], np.ndarray, float | None, int | None]:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except ValueError as exc:
        if "allow_pickle" in str(exc) or "Object arrays" in str(exc):
            raise StreamFileError(f"{path}: holds Python objects (pickled); a stream needs "
                                  "numeric arrays") from None
        raise StreamFileError(f"{path}: not a readable .npz archive ({exc})") from None
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, KeyError) as exc:
        raise StreamFileError(f"{path}: corrupt or truncated .npz archive ({exc})") from None
    fmt = arrays.pop("format", None)
    version = arrays.pop("version", None)
    if fmt is not None and str(fmt) == FORMAT and version is not None \
            and int(version) > VERSION:
        raise StreamFileError(f"{path}: written by a newer smcl (stream version {int(version)}, "
                              f"this one reads up to {VERSION})")
    hz = arrays.pop("hz", None)
    hz = float(hz) if hz is not None and hz.shape == () and hz.dtype.kind in "iuf" \
        and np.isfinite(hz) and hz > 0 else None
    n_sensors = arrays.pop("n_sensors", None)
    n_sensors = int(n_sensors) if n_sensors is not None and n_sensors.shape == () \
        and n_sensors.dtype.kind in "iu" else None
    columns = arrays.pop("columns", None)
    if not arrays:
        raise StreamFileError(f"{path}: the archive holds no samples")
    if "sensors" in arrays and "motors" in arrays:
        s = _numeric(path, "sensors", arrays.pop("sensors"))
        m = _numeric(path, "motors", arrays.pop("motors"))
        s = s[:, None] if s.ndim == 1 else s
        m = m[:, None] if m.ndim == 1 else m
        if s.ndim != 2 or m.ndim != 2 or s.shape[0] != m.shape[0]:
            raise StreamFileError(f"{path}: 'sensors' {s.shape} and 'motors' {m.shape} must be "
                                  "2-D with one row per sample each")
        return (default_columns(s.shape[1], m.shape[1]), np.hstack([s, m]), hz, s.shape[1])
    if len(arrays) != 1:
        raise StreamFileError(f"{path}: expected one 2-D array of samples (or 'sensors' and "
                              f"'motors'), found arrays {sorted(arrays)}")
    (name, table), = arrays.items()
    table = _numeric(path, name, table)
    if table.ndim != 2:
        raise StreamFileError(f"{path}: array {name!r} has shape {table.shape}; a stream is "
                              "2-D, one row per sample")
    if columns is not None:
        names = [str(c) for c in np.ravel(columns)]
        if len(names) != table.shape[1]:
            raise StreamFileError(f"{path}: {len(names)} column names for {table.shape[1]} "
                                  "columns")
    else:
        names = [str(i) for i in range(table.shape[1])]
    return names, table, hz, n_sensors


def _read_csv(path: Path) -> tuple[list[str], np.ndarray, float | None]:
    try:
        text = path.read_text()
    except UnicodeDecodeError as exc:
        raise StreamFileError(f"{path}: not a text file ({exc})") from None
    lines = text.splitlines()
    hz, header, body_at = None, None, len(lines)
    for index, line in enumerate(lines):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            found = re.search(r"\bhz=([0-9.eE+-]+)", stripped)
            if found:
                try:
                    hz = float(found.group(1))
                except ValueError:
                    hz = None
            continue
        cells = [c.strip() for c in next(csv.reader([line]))]
        if all(_is_number(c) for c in cells):
            raise StreamFileError(
                f"{path}: line {index + 1}: no header; the first line must name the columns "
                "(e.g. s0,...,s7,m0,m1)")
        if len(set(cells)) != len(cells) or any(not c for c in cells):
            raise StreamFileError(f"{path}: line {index + 1}: column names must be distinct "
                                  f"and non-empty, got {cells}")
        header, body_at = cells, index + 1
        break
    if header is None:
        raise StreamFileError(f"{path}: the file holds no header and no samples")
    if hz is not None and not (np.isfinite(hz) and hz > 0):
        hz = None
    body = lines[body_at:]
    table = _fast_table(body, len(header))
    if table is None:  # something is wrong: find it line by line, to say where
        table = _slow_table(path, header, body, body_at)
    return header, table, hz


def _csv_line_of(path: Path, row: int) -> int:
    """Return the 1-based line of `path` that holds sample `row` (after the header).

    Blank lines and ``#`` comments hold no sample, as in `_read_csv`; only called to say where
    something is wrong.
    """
    data = [i for i, line in enumerate(path.read_text().splitlines())
            if line.strip() and not line.lstrip().startswith("#")]
    return data[row + 1] + 1  # data[0] is the header


def _fast_table(body: list[str], width: int) -> np.ndarray | None:
    """Parse well-formed rows with numpy's C parser (20x faster); None if anything is off."""
    if not any(line.strip() and not line.lstrip().startswith("#") for line in body):
        return None
    try:
        table = np.loadtxt(io.StringIO("\n".join(body)), delimiter=",", comments="#",
                           dtype=np.float64, ndmin=2)
    except ValueError:
        return None
    return table if table.shape[1] == width else None


def _slow_table(path: Path, header: list[str], body: list[str], offset: int) -> np.ndarray:
    rows: list[list[float]] = []
    for lineno, line in enumerate(body, start=offset + 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = [c.strip() for c in next(csv.reader([line]))]
        if len(cells) != len(header):
            raise StreamFileError(f"{path}: line {lineno}: {len(cells)} values for "
                                  f"{len(header)} columns (ragged file)")
        row = []
        for name, cell in zip(header, cells, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise StreamFileError(f"{path}: line {lineno}, column {name!r}: {cell!r} is "
                                      "not a number") from None
            row.append(value)
        rows.append(row)
    return np.array(rows, dtype=np.float64).reshape(len(rows), len(header))


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _select(path: Path, names: list[str], n_sensors: int | None, sensors, motors
            ) -> tuple[list[int], list[int], list[str]]:
    """Return the indices of the sensor and motor columns, and the names of the others."""
    if (sensors is None) != (motors is None):
        raise StreamFileError(f"{path}: give both --sensors and --motors, or neither")
    if sensors is not None:
        sens = _resolve(path, names, sensors, "sensors")
        mots = _resolve(path, names, motors, "motors")
        both = set(sens) & set(mots)
        if both:
            raise StreamFileError(f"{path}: columns {[names[i] for i in sorted(both)]} are "
                                  "given as both sensors and motors")
    elif n_sensors is not None and 0 <= n_sensors <= len(names):
        sens, mots = list(range(n_sensors)), list(range(n_sensors, len(names)))
    else:
        sens, mots, unknown = [], [], []
        for i, name in enumerate(names):
            if _SENSOR.match(name):
                sens.append(i)
            elif _MOTOR.match(name):
                mots.append(i)
            elif name.lower() not in _CLOCK:
                unknown.append(name)
        if unknown:
            raise StreamFileError(
                f"{path}: unknown column(s) {unknown}: name sensors s0, s1, ... and motors "
                "m0, m1, ..., or say which columns are which with --sensors and --motors")
    if not sens and not mots:
        raise StreamFileError(f"{path}: no sensor or motor columns among {names}")
    used = set(sens) | set(mots)
    return sens, mots, [n for i, n in enumerate(names) if i not in used]


def _resolve(path: Path, names: list[str], spec, what: str) -> list[int]:
    items: list = spec.split(",") if isinstance(spec, str) else list(spec)
    out: list[int] = []
    for item in items:
        item = item.strip() if isinstance(item, str) else item
        if isinstance(item, str) and item in names:
            out.append(names.index(item))
            continue
        if isinstance(item, str) and re.fullmatch(r"\d+-\d+", item):
            lo, hi = (int(v) for v in item.split("-"))
            if lo > hi:
                raise StreamFileError(f"{path}: --{what} range {item!r} runs backwards")
            idx = list(range(lo, hi + 1))
        elif isinstance(item, (int, np.integer)) or (isinstance(item, str) and item.isdigit()):
            idx = [int(item)]
        else:
            raise StreamFileError(f"{path}: --{what}: no column {item!r}; columns are {names}")
        for i in idx:
            if not 0 <= i < len(names):
                raise StreamFileError(f"{path}: --{what}: column index {i} out of range "
                                      f"0..{len(names) - 1}")
        out.extend(idx)
    if len(set(out)) != len(out):
        raise StreamFileError(f"{path}: --{what} names a column twice")
    return out


def read_truth(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a truth file written by `write_truth` (or `StreamRecorder`); columns by name."""
    path = Path(path)
    kind = _format_of(path)
    if not path.is_file():
        raise StreamFileError(f"{path}: no such truth file")
    if kind == "npz":
        try:
            with np.load(path, allow_pickle=False) as data:
                out = {n: data[n] for n in data.files if n not in ("format", "version")}
        except (ValueError, zipfile.BadZipFile, zlib.error, EOFError, OSError) as exc:
            raise StreamFileError(f"{path}: corrupt truth file ({exc})") from None
        return out
    rows = list(csv.reader(path.read_text().splitlines()))
    if not rows:
        raise StreamFileError(f"{path}: the truth file is empty")
    header, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(header):
        values = [r[j] for r in body]
        try:
            out[name] = np.array([float(v) for v in values])
        except ValueError:
            out[name] = np.array(values, dtype=str)
    return out


# ---------------------------------------------------------------------------------------------
# a session observer


class StreamRecorder:
    """Observer of `app.session.Session` that keeps its sensorimotor stream and ground truth.

    Call `write` after the session (also after an interrupted one): the stream goes to `path`,
    the truth to `truth_path(path)`.

    Parameters
    ----------
    path : path-like
        The stream file (``.npz`` or ``.csv``); checked now, so that a bad extension fails
        before the session starts.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        _format_of(self.path)
        self.hz: float | None = None
        self._reset()

    def _reset(self) -> None:
        self.sm: list[np.ndarray] = []
        self.truth: dict[str, list] = {k: [] for k in (
            "step", "sim_time", "x", "y", "yaw", "nearest_type", "nearest_id",
            "nearest_distance", "winner")}
        self.n_sensors: int | None = None

    def on_reset(self, session: Any) -> None:
        """Start afresh; note the control rate."""
        self._reset()
        self.hz = getattr(getattr(session, "config", None), "control_hz", None)

    def on_step(self, session: Any, record: Any, events: list) -> None:
        """Keep this step's sensorimotor vector and its truth."""
        self.sm.append(np.asarray(record.sm, dtype=np.float64))
        if self.n_sensors is None:
            self.n_sensors = len(record.obs)
        info = record.info
        pose = info.get("pose", (np.nan, np.nan, np.nan))
        t = self.truth
        t["step"].append(record.step)
        t["sim_time"].append(record.sim_time)
        t["x"].append(float(pose[0]))
        t["y"].append(float(pose[1]))
        t["yaw"].append(float(pose[2]))
        t["nearest_type"].append(str(info.get("nearest_type", "")))
        t["nearest_id"].append(int(info.get("nearest_id", -1)))
        t["nearest_distance"].append(float(info.get("nearest_distance", np.nan)))
        t["winner"].append(str(record.winner))

    def on_close(self, session: Any) -> None:
        """Nothing to release (`write` is the caller's)."""

    def write(self) -> tuple[Path, Path] | None:
        """Write the stream and its truth; return both paths, or None if no step was taken."""
        if not self.sm:
            return None
        X = np.vstack(self.sm)
        write_stream(self.path, X, n_sensors=self.n_sensors, hz=self.hz)
        truth = {k: np.asarray(v) for k, v in self.truth.items()}
        return self.path, write_truth(truth_path(self.path), truth)
