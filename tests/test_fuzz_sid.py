"""Fuzzing the SID reader with damaged real files: bit flips, truncations, overwritten bytes, and
structural edits (deleted objects, changed types, shapes and attributes). Every failure must be a
flexsid error with a message naming the file, never an uncaught exception."""

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexsid.errors import FlexsidError
from flexsid.sid import read_sid_hdf5, write_sid_hdf5


@pytest.fixture(scope="module")
def good(tmp_path_factory, paper_beam):
    from reducer.reduce import reduce

    p = tmp_path_factory.mktemp("sid") / "c1.sid.h5"
    write_sid_hdf5(reduce(paper_beam, "C1"), p)
    return p


def _read(path: Path):
    try:
        read_sid_hdf5(path)
        return "ok"
    except FlexsidError as exc:
        assert path.name in str(exc), str(exc)
        assert "\n" not in str(exc)
        return "refused"


SETTINGS = dict(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@settings(**SETTINGS)
@given(st.lists(st.tuples(st.floats(0, 1), st.integers(0, 7)), min_size=1, max_size=8))
def test_bit_flips(tmp_path, good, flips):
    data = bytearray(good.read_bytes())
    for pos, bit in flips:
        i = int(pos * (len(data) - 1))
        data[i] ^= 1 << bit
    p = tmp_path / "flipped.sid.h5"
    p.write_bytes(bytes(data))
    _read(p)


@settings(**SETTINGS)
@given(st.floats(0, 1), st.binary(min_size=0, max_size=64))
def test_truncation_and_overwrite(tmp_path, good, frac, junk):
    data = good.read_bytes()
    cut = int(frac * len(data))
    p = tmp_path / "cut.sid.h5"
    p.write_bytes(data[:cut] + junk)
    result = _read(p)
    if cut < len(data) // 2 and not junk:
        assert result == "refused"


def _datasets(path):
    names = []
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: names.append(n) if isinstance(o, (h5py.Dataset, h5py.Group)) else None)
    return sorted(names)


EDITS = ("delete", "to_string", "reshape", "nan", "attr_delete", "attr_string", "attr_negative")


@settings(**SETTINGS)
@given(st.data())
def test_structural_edits(tmp_path, good, data):
    p = tmp_path / "edited.sid.h5"
    shutil.copy(good, p)
    names = _datasets(good)
    edits = data.draw(st.lists(st.tuples(st.sampled_from(EDITS), st.sampled_from(names)), min_size=1, max_size=3))
    with h5py.File(p, "a") as f:
        for op, name in edits:
            if name not in f:
                continue
            obj = f[name]
            if op == "delete":
                del f[name]
            elif isinstance(obj, h5py.Dataset) and op in ("to_string", "reshape", "nan"):
                a = obj[()]
                del f[name]
                if op == "to_string":
                    f[name] = "garbage"
                elif op == "reshape":
                    f[name] = np.zeros(np.asarray(a).size + 1)
                elif np.asarray(a).dtype.kind == "f" and np.asarray(a).size:
                    b = np.array(a, dtype=float)
                    b.flat[0] = np.nan
                    f[name] = b
                else:
                    f[name] = a
            elif op.startswith("attr") and len(obj.attrs):
                key = data.draw(st.sampled_from(sorted(obj.attrs.keys())))
                if op == "attr_delete":
                    del obj.attrs[key]
                elif op == "attr_string":
                    obj.attrs[key] = "garbage"
                else:
                    obj.attrs[key] = -3
    _read(p)


def test_a_foreign_hdf5_and_a_text_file(tmp_path):
    p = tmp_path / "foreign.sid.h5"
    with h5py.File(p, "w") as f:
        f["x"] = np.arange(3)
    assert _read(p) == "refused"
    t = tmp_path / "text.sid.h5"
    t.write_text("not hdf5 at all")
    assert _read(t) == "refused"
