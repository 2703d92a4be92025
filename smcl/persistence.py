"""Lifelong memory on disk: save and load concepts (with all their statistics and occurrences).

The file is a NumPy ``.npz`` archive read with ``allow_pickle=False`` (so loading never runs
code): one JSON header (``__smcl__``) naming the format, its version, the learner configuration
the concepts were learned under and every concept's scalar fields, plus one array per concept
array field (a field that is a list of arrays, such as ``exemplars``, one array per item, named
``name.0``, ``name.1``, ...). Version 2 added such lists, version 3 a concept's growth contexts
(``contexts``, ``context_spans``), version 4 its exemplars' places in the stream
(``exemplar_starts``, ``exemplar_spans``); older files load as before, their concepts without
contexts or places (such a concept never splits).
Writes are atomic: the archive is written to a temporary file in the same folder, flushed to
disk, then renamed over the target, so a crash mid-write leaves the old file whole.

A file that is corrupt, truncated, of another format, or of a newer version than this code
reads raises `MemoryFileError` naming the problem; nothing is overwritten by a failed load.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import tempfile
import zipfile
import zlib
from pathlib import Path

import numpy as np

from smcl.errors import SmclError

FORMAT = "smcl-concepts"
VERSION = 4
_HEADER = "__smcl__"


class MemoryFileError(SmclError, ValueError):
    """A concept file that cannot be read: corrupt, truncated, foreign, or from a newer version."""


def _split(concept) -> tuple[dict, dict[str, np.ndarray]]:
    """Split a concept dataclass into JSON-able scalars and arrays."""
    scalars, arrays = {}, {}
    for f in dataclasses.fields(concept):
        value = getattr(concept, f.name)
        if isinstance(value, np.ndarray):
            arrays[f.name] = value
        elif isinstance(value, list) and value and all(isinstance(v, np.ndarray) for v in value):
            scalars[f.name] = {"arrays": len(value)}
            arrays.update({f"{f.name}.{j}": v for j, v in enumerate(value)})
        elif isinstance(value, (list, tuple)):
            # sequences keep their type, and so do their items (occurrences are (start, stop))
            scalars[f.name] = {"seq": type(value).__name__,
                               "items": [_item(v) for v in value]}
        elif isinstance(value, (np.integer, np.floating)):
            scalars[f.name] = value.item()
        else:
            scalars[f.name] = value
    return scalars, arrays


def _item(v):
    if isinstance(v, (list, tuple)):
        return {"seq": type(v).__name__, "items": [_item(x) for x in v]}
    return v.item() if isinstance(v, (np.integer, np.floating)) else v


def _unitem(v):
    if isinstance(v, dict) and set(v) == {"seq", "items"}:
        items = [_unitem(x) for x in v["items"]]
        return tuple(items) if v["seq"] == "tuple" else items
    return v


def _join(scalars: dict, arrays: dict[str, np.ndarray]) -> dict:
    fields = {}
    for name, value in scalars.items():
        if isinstance(value, dict) and set(value) == {"arrays"}:
            fields[name] = [arrays.pop(f"{name}.{j}") for j in range(int(value["arrays"]))]
        else:
            fields[name] = _unitem(value)
    fields.update(arrays)
    return fields


def save_concepts(path: str | os.PathLike, concepts, *, config=None, extra: dict | None = None
                  ) -> Path:
    """Write concepts to `path` atomically.

    Parameters
    ----------
    path : path-like
        Target file (conventionally ``*.npz``).
    concepts : iterable of dataclass instances
        Usually ``learner.long_term`` (``smcl.concept.Concept``).
    config : dataclass, optional
        The ``LearnerConfig`` the concepts were learned under; stored so that a load can check
        that the sensorimotor layout matches.
    extra : dict, optional
        JSON-able metadata to keep beside the concepts (seed, session, ...).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    path = Path(path)
    header: dict = {"format": FORMAT, "version": VERSION, "concepts": [], "extra": extra or {}}
    if config is not None:
        header["config"] = {f.name: getattr(config, f.name) for f in dataclasses.fields(config)
                            if not f.name.startswith("_")}
    payload: dict[str, np.ndarray] = {}
    for i, concept in enumerate(concepts):
        scalars, arrays = _split(concept)
        header["concepts"].append({"scalars": scalars, "arrays": sorted(arrays)})
        for name, arr in arrays.items():
            payload[f"c{i}.{name}"] = arr
    blob = json.dumps(header, default=_json_default).encode()
    payload[_HEADER] = np.frombuffer(blob, dtype=np.uint8)
    buf = io.BytesIO()
    np.savez_compressed(buf, **payload)
    return atomic_write(path, buf.getvalue())


def atomic_write(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` so that a crash leaves either the old file or the new one, whole.

    The bytes go to a temporary file in the same folder, are flushed to disk, and the file is
    renamed over `path`; on any failure the temporary file is removed and `path` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would hide the file from its readers
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _json_default(value):
    if isinstance(value, (np.integer, np.floating)):
        return value.item()
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    raise TypeError(f"cannot store a {type(value).__name__} in a concept file")


def read_header(path: str | os.PathLike) -> dict:
    """Return the JSON header of a concept file, checking format and version."""
    return _open(path)[0]


def _open(path) -> tuple[dict, dict[str, np.ndarray]]:
    path = Path(path)
    if not path.is_file():
        raise MemoryFileError(f"{path}: no such concept file")
    with open(path, "rb") as fh:
        magic = fh.read(4)
    if magic and not magic.startswith(b"PK"):  # every .npz is a zip archive
        raise MemoryFileError(f"{path}: not an smcl concept file (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as data:
            if _HEADER not in data.files:
                raise MemoryFileError(f"{path}: not an smcl concept file (no {_HEADER} header)")
            header = json.loads(bytes(data[_HEADER]).decode())
            arrays = {name: data[name] for name in data.files if name != _HEADER}
    except MemoryFileError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError) as exc:
        raise MemoryFileError(f"{path}: corrupt or truncated concept file ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise MemoryFileError(f"{path}: not an smcl concept file (format {header.get('format')!r})"
                              if isinstance(header, dict) else f"{path}: malformed header")
    version = header.get("version")
    if not isinstance(version, int) or version < 1:
        raise MemoryFileError(f"{path}: malformed version {version!r}")
    if version > VERSION:
        raise MemoryFileError(
            f"{path}: written by a newer smcl (file version {version}, this one reads up to "
            f"{VERSION}); upgrade smcl to read it"
        )
    return header, arrays


def load_concepts(path: str | os.PathLike, *, concept_type=None, n_sensors: int | None = None,
                  n_motors: int | None = None) -> tuple[list, dict]:
    """Read concepts written by `save_concepts`.

    Parameters
    ----------
    path : path-like
        The concept file.
    concept_type : type, optional
        The dataclass to rebuild; defaults to ``smcl.concept.Concept``.
    n_sensors, n_motors : int, optional
        When given, the file's sensorimotor layout must match, or `MemoryFileError` is raised.

    Returns
    -------
    concepts : list
        The concepts, in the order saved.
    header : dict
        The file's header (``config``, ``extra``, ``version``).
    """
    if concept_type is None:
        from smcl.concept import Concept as concept_type  # noqa: N813
    header, arrays = _open(path)
    config = header.get("config") or {}
    for name, want in (("n_sensors", n_sensors), ("n_motors", n_motors)):
        have = config.get(name)
        if want is not None and have is not None and have != want:
            raise MemoryFileError(
                f"{path}: concepts were learned with {name}={have}, this learner has {want}"
            )
    concepts = []
    for i, entry in enumerate(header.get("concepts", [])):
        try:
            fields = _join(entry["scalars"], {n: arrays[f"c{i}.{n}"] for n in entry["arrays"]})
            concepts.append(concept_type(**fields))
        except (KeyError, TypeError, ValueError) as exc:
            raise MemoryFileError(f"{path}: concept {i} cannot be rebuilt ({exc})") from None
    return concepts, header
