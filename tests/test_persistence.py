import dataclasses
import json
import os
import zipfile

import numpy as np
import pytest

from smcl import LearnerConfig
from smcl.persistence import (
    VERSION,
    MemoryFileError,
    load_concepts,
    read_header,
    save_concepts,
)


@dataclasses.dataclass
class C:  # the shape of smcl.concept.Concept, for tests independent of it
    id: int
    center: np.ndarray
    dims: tuple
    mu: float
    sigma: float
    n: int
    kind: str
    occurrences: list


def some_concepts(k=3, seed=0):
    rng = np.random.default_rng(seed)
    return [C(i, rng.normal(size=(50 + i, 3)), (0, 8, 9), float(rng.random()), 0.01 * i, 3 + i,
              "sensorimotor", [(10 * i, 10 * i + 50), (500, 550)]) for i in range(k)]


def assert_same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        for f in dataclasses.fields(x):
            u, v = getattr(x, f.name), getattr(y, f.name)
            if isinstance(u, np.ndarray):
                np.testing.assert_array_equal(u, v)
                assert u.dtype == v.dtype
            else:
                assert u == v and type(u) is type(v), f.name


def test_round_trip_keeps_every_field_and_type(tmp_path):
    cs = some_concepts()
    path = save_concepts(tmp_path / "lm.npz", cs, config=LearnerConfig(), extra={"seed": 7})
    back, header = load_concepts(path, concept_type=C, n_sensors=8, n_motors=2)
    assert_same(cs, back)
    assert header["version"] == VERSION and header["extra"] == {"seed": 7}
    assert header["config"]["l_min"] == 120
    assert read_header(path)["config"]["n_sensors"] == 8


def test_layout_mismatch_is_refused(tmp_path):
    path = save_concepts(tmp_path / "lm.npz", some_concepts(), config=LearnerConfig())
    with pytest.raises(MemoryFileError, match="n_sensors=8, this learner has 6"):
        load_concepts(path, concept_type=C, n_sensors=6)


def test_truncated_corrupt_foreign_and_newer_files_get_clear_errors(tmp_path):
    good = save_concepts(tmp_path / "lm.npz", some_concepts())
    blob = good.read_bytes()
    cases = {}
    (tmp_path / "trunc.npz").write_bytes(blob[: len(blob) // 2])
    cases["trunc.npz"] = "corrupt or truncated"
    (tmp_path / "junk.npz").write_bytes(b"hello, not a zip")
    cases["junk.npz"] = r"not an smcl concept file \(not an .npz archive\)"
    (tmp_path / "stream.csv").write_text("s0,m0\n1,2\n")
    cases["stream.csv"] = r"not an \.npz archive"
    np.savez(tmp_path / "foreign.npz", x=np.arange(3))
    cases["foreign.npz"] = "not an smcl concept file"
    header = json.dumps({"format": "smcl-concepts", "version": VERSION + 1, "concepts": []})
    np.savez(tmp_path / "newer.npz", __smcl__=np.frombuffer(header.encode(), np.uint8))
    cases["newer.npz"] = "newer smcl"
    cases["missing.npz"] = "no such concept file"
    for name, words in cases.items():
        with pytest.raises(MemoryFileError, match=words):
            load_concepts(tmp_path / name, concept_type=C)


def test_a_failed_write_leaves_the_old_file_whole(tmp_path, monkeypatch):
    path = save_concepts(tmp_path / "lm.npz", some_concepts(2))
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        save_concepts(path, some_concepts(5, seed=1))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["lm.npz"]  # no temp file left behind
    assert zipfile.is_zipfile(path)


def test_round_trip_of_real_concepts(tmp_path):
    from smcl.concept import Concept

    rng = np.random.default_rng(3)
    cs = [Concept(id=i, center=rng.random((130, 3)), dims=(1, 8, 9), mu=0.1, sigma=0.01, n=4,
                  occurrences=[(5, 135), (900, 1030)]) for i in range(2)]
    path = save_concepts(tmp_path / "lm.npz", cs, config=LearnerConfig())
    back, _ = load_concepts(path)
    assert_same(cs, back)
