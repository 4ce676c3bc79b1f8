"""The SID HDF5 contract: layout as docs/sid-hdf5.md states it, lossless round trip, and every
kind of bad file ending in an InputError that names the file and what is wrong."""

import h5py
import numpy as np
import pytest

from flexsid.errors import InputError
from flexsid.sid import (BODY_OBJECTS, M1_INDEX_ORDER, SCHEMA_VERSION, check_identities, read_sid_hdf5,
                         write_sid_hdf5)
from flexsid.sid_hdf5 import file_digest
from reducer.reduce import reduce


@pytest.fixture(scope="module")
def c7(paper_beam):
    return reduce(paper_beam, "C7")


@pytest.fixture()
def c7_file(c7, tmp_path):
    p = tmp_path / "c7.sid.h5"
    write_sid_hdf5(c7, p)
    return p


def _all_taylors(sid):
    out = dict(sid.body_objects())
    for lb, nd in sid.frames.items():
        out.update({f"frame/{lb}/{k}": t for k, t in nd.objects().items()})
    return out


def test_layout(c7_file):
    with h5py.File(c7_file, "r") as f:
        assert f.attrs["format"] == "flexsid SID" and int(f.attrs["schema_version"]) == SCHEMA_VERSION
        for key in ("units", "frame_type", "mode_normalisation", "ap_convention", "oe_column_order", "damping"):
            assert key in f.attrs
        assert f.attrs["oe_column_order"] == "xx, yy, zz, xy, yz, zx" and f.attrs["frame_type"] == "chord"
        assert "columns" in f.attrs["ap_convention"] and f.attrs["damping"].startswith("none")
        assert f["refmod"].attrs["mass"] == pytest.approx(10.08) and f["refmod"].attrs["nelastq"] == 8
        assert f["refmod/ielastq"].shape == (8,)
        assert list(f["frame"].attrs["node_order"]) == ["1", "2", "3"]
        for lb in "123":
            assert set(f[f"frame/{lb}"]) == {"origin", "phi", "psi", "AP", "sigma"}
        for name in BODY_OBJECTS + ("frame/3/phi", "frame/2/sigma"):
            g = f[name]
            assert {"order", "nrow", "ncol", "nq", "nqn", "structure"} <= set(g.attrs)
            assert g["M0"].shape == (g.attrs["nrow"], g.attrs["ncol"])
            if g.attrs["order"] >= 1:
                assert g["M1"].shape == (g.attrs["nrow"], g.attrs["ncol"], g.attrs["nq"])
                assert g["M1"].attrs["index_order"] == M1_INDEX_ORDER
        assert f["Me"].attrs["structure"] == 2 and f["Ct"].attrs["order"] == 1 and f["Ke"].attrs["order"] == 0
        assert f["Gr"]["M0"].shape == (3, 24) and f["Ge"]["M0"].shape == (8, 24) and f["Oe"]["M0"].shape == (8, 6)
        for extra in ("modes/frequencies_hz", "modes/kinds", "modes/names", "mesh/points", "mesh/cells/line",
                      "fields/displacement", "fields/rotation", "stiffening/Cr", "stiffening/Oe", "section_forces/x"):
            assert extra in f, extra
        p = f["provenance"].attrs
        assert p["modeset_name"] == "C7" and len(p["model_sha256"]) == 64 and "frame = \"chord\"" in p["modeset_text"]
        assert "created" in p and "flexsid_version" in p


def test_round_trip_is_lossless(c7, c7_file):
    back = read_sid_hdf5(c7_file)
    a, b = _all_taylors(c7), _all_taylors(back)
    assert a.keys() == b.keys()
    for k in a:
        ta, tb = a[k], b[k]
        assert (ta.order, ta.nrow, ta.ncol, ta.nq, ta.structure) == (tb.order, tb.nrow, tb.ncol, tb.nq, tb.structure), k
        assert np.array_equal(ta.M0, tb.M0), k
        assert (ta.M1 is None and tb.M1 is None) or np.array_equal(ta.M1, tb.M1), k
    assert back.refmod == c7.refmod and back.mode_kinds == c7.mode_kinds and back.mode_names == c7.mode_names
    assert np.array_equal(back.frequencies_hz, c7.frequencies_hz)
    assert back.conventions == c7.conventions and back.provenance == c7.provenance
    assert np.array_equal(back.fields["displacement"], c7.fields["displacement"])
    assert np.array_equal(back.groups["stiffening"]["Oe"], c7.groups["stiffening"]["Oe"])
    assert back.groups["modes"]["types"] == c7.groups["modes"]["types"]
    q = np.linspace(-1, 1, 8) * 1e-3
    assert np.allclose(back.frames["3"].phi.evaluate(q), c7.frames["3"].phi.M0 + c7.frames["3"].phi.M1 @ q)


def test_same_inputs_same_datasets(paper_beam, tmp_path):
    """Dates live in attributes; every dataset is reproducible (batch runs hash them)."""
    p1, p2 = tmp_path / "a.h5", tmp_path / "b.h5"
    write_sid_hdf5(reduce(paper_beam, "T7"), p1)
    write_sid_hdf5(reduce(paper_beam, "T7"), p2)
    with h5py.File(p1, "r") as f, h5py.File(p2, "r") as g:
        names = []
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        for n in names:
            assert np.array_equal(f[n][()], g[n][()]), n


def _expect(path, *fragments):
    with pytest.raises(InputError) as e:
        read_sid_hdf5(path)
    msg = str(e.value)
    assert msg.startswith(path.name + ": ") and "\n" not in msg
    for frag in fragments:
        assert frag in msg, msg
    return msg


def test_truncated_file(c7_file, tmp_path):
    bad = tmp_path / "cut.sid.h5"
    bad.write_bytes(c7_file.read_bytes()[: c7_file.stat().st_size // 3])
    _expect(bad, "not a readable HDF5 file")


def test_foreign_files(tmp_path):
    txt = tmp_path / "notes.sid.h5"
    txt.write_text("hello")
    _expect(txt, "not a readable HDF5 file")
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.create_dataset("x", data=[1, 2, 3])
    _expect(other, "is not a flexsid SID file")
    _expect(tmp_path / "missing.sid.h5", "not found")


def test_wrong_version(c7_file):
    with h5py.File(c7_file, "a") as f:
        f.attrs["schema_version"] = 99
    _expect(c7_file, "schema version 99", f"reads version {SCHEMA_VERSION}")


@pytest.mark.parametrize("edit,fragments", [
    (lambda f: f.__delitem__("Oe"), ("Oe is missing",)),
    (lambda f: f.__delitem__("frame/2/phi"), ("frame/2/phi is missing",)),
    (lambda f: f["Ct"].attrs.__setitem__("nrow", 7), ("Ct", "M0 has shape (8, 3)")),
    (lambda f: f["Ke"].__delitem__("M0"), ("Ke/M0 is missing",)),
    (lambda f: f["Cr"]["M1"].attrs.__setitem__("index_order", "row, mode, col"), ("Cr/M1", "index order")),
    (lambda f: f.attrs.__delitem__("frame_type"), ("frame_type",)),
    (lambda f: f["refmod"].attrs.__setitem__("nelastq", 5), ("refmod.ielastq", "8 names for 5")),
])
def test_damaged_content(c7_file, edit, fragments):
    with h5py.File(c7_file, "a") as f:
        edit(f)
    _expect(c7_file, *fragments)


def reseal(f):
    """Recompute the digest of a file edited in place (a crafted file that passes the checksum)."""
    f.attrs["sha256"] = file_digest(f)


def test_nonfinite_values_rejected(c7_file):
    with h5py.File(c7_file, "a") as f:
        f["Me/M0"][0, 0] = np.nan
    _expect(c7_file, "checksum mismatch: the file was changed or damaged after it was written")
    with h5py.File(c7_file, "a") as f:
        reseal(f)
    _expect(c7_file, "Me", "non-finite")


def test_checksum_covers_datasets_and_attributes(c7_file, tmp_path):
    edits = [lambda f: f["Ke/M0"].__setitem__((0, 0), f["Ke/M0"][0, 0] * (1 + 1e-15)),
             lambda f: f["section_forces/x"].__setitem__(0, 1.0),
             lambda f: f["provenance"].attrs.__setitem__("modeset_name", "C8"),
             lambda f: f["modes/names"].__setitem__(0, "renamed"),
             lambda f: f["refmod"].attrs.__setitem__("mass", 10.0800001),
             lambda f: f.attrs.__setitem__("sha256", "0" * 64),
             lambda f: f.attrs.__delitem__("sha256")]
    for i, edit in enumerate(edits):
        p = tmp_path / f"e{i}.sid.h5"
        p.write_bytes(c7_file.read_bytes())
        with h5py.File(p, "a") as f:
            edit(f)
        _expect(p, "checksum")


def test_atomic_write_keeps_old_file(c7_file):
    before = c7_file.read_bytes()
    broken = read_sid_hdf5(c7_file)
    broken.Me.M0 = broken.Me.M0[:2]  # the writer refuses before it touches the file
    with pytest.raises(ValueError, match="Me"):
        write_sid_hdf5(broken, c7_file)
    assert c7_file.read_bytes() == before
    assert not [p for p in c7_file.parent.iterdir() if ".part" in p.name]


def test_identity_check_catches_a_broken_file(c7, c7_file):
    with h5py.File(c7_file, "a") as f:
        f["Ge/M0"][0, 5] += 1.0
        reseal(f)
    failed = [c[0] for c in check_identities(read_sid_hdf5(c7_file)) if not c[1]]
    assert failed == ["Ge_l = 2 Cr.M1_l (mass part)"]


def test_a_file_read_again_is_a_copy_and_a_changed_one_is_checked_again(c7_file, monkeypatch):
    """The per-process read cache (by the bytes of the file and the FLEXSID_* limits): an unchanged file
    gives an equal, independent SID; one flipped byte (same size) is read afresh and refused; a tighter
    memory limit is a new key, so its check runs."""
    a = read_sid_hdf5(c7_file)
    b = read_sid_hdf5(c7_file)
    assert b is not a and np.array_equal(a.Me.M0, b.Me.M0)
    b.Me.M0[0, 0] = -1.0  # the caller owns its copy
    assert read_sid_hdf5(c7_file).Me.M0[0, 0] == a.Me.M0[0, 0]
    monkeypatch.setenv("FLEXSID_MAX_MEMORY", "1K")
    with pytest.raises(InputError, match="FLEXSID_MAX_MEMORY"):
        read_sid_hdf5(c7_file)
    monkeypatch.delenv("FLEXSID_MAX_MEMORY")
    with h5py.File(c7_file, "a") as f:  # a changed number: the checksum catches it on the fresh read
        f["Me/M0"][0, 0] = 2.0 * f["Me/M0"][0, 0]
    with pytest.raises(InputError, match="checksum mismatch"):
        read_sid_hdf5(c7_file)
