"""Fuzzing the SID reader with damaged real files: bit flips, truncations, overwritten bytes, and
structural edits (deleted objects, changed types, shapes and attributes, with the digest
recomputed so that the checks behind the checksum are fuzzed too). Every failure must be a
flexsid error with a message naming the file, never an uncaught exception; no single bit flip
that changes a number may pass the reader and validate."""

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexsid.errors import FlexsidError
from flexsid.sid import check_identities, read_sid_hdf5, write_sid_hdf5
from flexsid.sid_hdf5 import file_digest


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


SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])  # examples: conftest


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
@given(st.data(), st.booleans())
def test_structural_edits(tmp_path, good, data, reseal):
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
        if reseal:
            f.attrs["sha256"] = file_digest(f)
    _read(p)


def test_a_foreign_hdf5_and_a_text_file(tmp_path):
    p = tmp_path / "foreign.sid.h5"
    with h5py.File(p, "w") as f:
        f["x"] = np.arange(3)
    assert _read(p) == "refused"
    t = tmp_path / "text.sid.h5"
    t.write_text("not hdf5 at all")
    assert _read(t) == "refused"


# ------------------------------------------------------------------------------------------
# the bit-flip experiment: single flips at random positions of a real file
# ------------------------------------------------------------------------------------------

def _raw(path: Path) -> dict | None:
    """Every dataset and attribute as h5py reads it, without the SID reader's checks (None: unreadable)."""
    out = {}
    try:
        with h5py.File(path, "r") as f:
            def visit(name, obj):
                if isinstance(obj, h5py.Dataset):
                    out[name] = obj[()]
                for k in obj.attrs:
                    out[f"{name}@{k}"] = obj.attrs[k]
            f.visititems(visit)
            for k in f.attrs:
                out[f"@{k}"] = f.attrs[k]
    except Exception:  # noqa: BLE001 - a damaged file may fail anywhere inside h5py
        return None
    return out


def _same(a, b) -> bool:
    if a.keys() != b.keys():
        return False
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.shape != y.shape or x.dtype != y.dtype:
            return False
        if x.dtype.kind in "fc":
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif not np.array_equal(x, y):
            return False
    return True


def flip_experiment(good: Path, tmp: Path, flips: int, seed: int, classify_all: bool = True) -> dict:
    """Flip one bit at ``flips`` random positions of ``good``, one file each; count what happens.

    ``changed``: flips after which h5py itself reads different numbers, text or attributes (or
    cannot read the file; counted for every flip only with ``classify_all``, else for the flips
    that pass); ``passed_changed``: flips that change something and still pass read_sid_hdf5 and
    every identity of validate (must be 0).
    """
    rng = np.random.default_rng(seed)
    data = good.read_bytes()
    base = _raw(good)
    counts = {"tried": 0, "changed": 0, "refused": 0, "passed_unchanged": 0, "passed_changed": 0}
    p = tmp / "flip.sid.h5"
    for pos, bit in zip(rng.integers(0, len(data), flips), rng.integers(0, 8, flips)):
        b = bytearray(data)
        b[pos] ^= 1 << int(bit)
        p.write_bytes(bytes(b))
        counts["tried"] += 1
        try:
            sid = read_sid_hdf5(p)
            ok = all(c[1] for c in check_identities(sid))
        except FlexsidError as exc:
            assert p.name in str(exc) and "\n" not in str(exc)
            ok = False
        changed = False
        if ok or classify_all:
            raw = _raw(p)
            changed = raw is None or not _same(raw, base)
        counts["changed"] += changed
        if not ok:
            counts["refused"] += 1
        elif changed:
            counts["passed_changed"] += 1
        else:
            counts["passed_unchanged"] += 1
    return counts


def test_single_bit_flips_that_change_numbers_never_pass(good, tmp_path):
    counts = flip_experiment(good, tmp_path, 24, seed=13, classify_all=False)  # 300 with -m slow
    assert counts["passed_changed"] == 0, counts
    assert counts["refused"] > 0


@pytest.mark.slow
def test_single_bit_flips_300(good, tmp_path):
    counts = flip_experiment(good, tmp_path, 300, seed=2026)
    print(counts)
    assert counts["passed_changed"] == 0, counts
