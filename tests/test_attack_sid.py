"""SID files crafted as an attacker would: pointers out of the file (external storage, virtual
datasets, external and soft links), declared shapes far beyond the data, payloads of the wrong
type, hostile attributes and text, changed data, unphysical matrices, damaged side groups and a
full disk. Every one ends in exit code 1 (2 for usage) with one line naming the file and the
place, no traceback, and nothing read from outside the file."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from flexsid.errors import InputError
from flexsid.sid import read_sid_hdf5, write_sid_hdf5
from flexsid.sid_hdf5 import file_digest

PASSWD = Path("/etc/passwd")


def cli(*args, cwd=None, env=None):
    return subprocess.run([sys.executable, "-m", "flexsid.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=120)


@pytest.fixture(scope="module")
def sid_c1(paper_beam):
    from reducer.reduce import reduce

    return reduce(paper_beam, "C1")


@pytest.fixture(scope="module")
def good(tmp_path_factory, sid_c1):
    p = tmp_path_factory.mktemp("good") / "c1.sid.h5"
    write_sid_hdf5(sid_c1, p)
    return p


def crafted(good, tmp_path, edit, name="crafted.sid.h5", reseal=False):
    """A copy of the good file edited with h5py (``reseal``: with the digest recomputed)."""
    p = tmp_path / name
    p.write_bytes(good.read_bytes())
    with h5py.File(p, "a") as f:
        edit(f)
        if reseal:
            f.attrs["sha256"] = file_digest(f)
    return p


def refused(path, *fragments):
    with pytest.raises(InputError) as e:
        read_sid_hdf5(path)
    msg = str(e.value)
    assert msg.startswith(path.name + ": ") and "\n" not in msg, msg
    for frag in fragments:
        assert frag in msg, msg
    return msg


def one_line_failure(r, name, *fragments, code=1):
    assert r.returncode == code, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and "Error:" not in r.stderr.replace("error:", ""), r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert name in lines[0], lines[0]
    for frag in fragments:
        assert frag in lines[0], lines[0]
    return lines[0]


def passwd_leaked(text: str) -> bool:
    if not PASSWD.is_file():
        return False
    lines = [ln for ln in PASSWD.read_text(errors="replace").splitlines() if len(ln) > 8]
    return any(ln[:12] in text for ln in lines) or "root:x:" in text


def replace(f, path, **kwargs):
    del f[path]
    return f.create_dataset(path, **kwargs)


# ------------------------------------------------------------------------------------------
# data, never a pointer
# ------------------------------------------------------------------------------------------

def test_mode_names_from_the_password_file(good, tmp_path):
    """ielastq with external raw storage in /etc/passwd: info refuses and prints none of it."""
    p = crafted(good, tmp_path, lambda f: replace(f, "refmod/ielastq", shape=(2,), dtype="S64",
                                                  external=[(str(PASSWD), 0, h5py.h5f.UNLIMITED)]))
    r = cli("info", p)
    one_line_failure(r, p.name, "refmod/ielastq", "external file")
    assert not passwd_leaked(r.stdout + r.stderr) and r.stdout == ""


def test_de_from_the_zero_device(good, tmp_path):
    p = crafted(good, tmp_path, lambda f: replace(f, "De/M0", shape=(2, 2), dtype="f8",
                                                  external=[("/dev/zero", 0, h5py.h5f.UNLIMITED)]))
    one_line_failure(cli("validate", p), p.name, "De/M0", "external file")


def test_virtual_dataset(good, tmp_path):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as g:
        g["x"] = np.eye(2)

    def edit(f):
        del f["Ke/M0"]
        layout = h5py.VirtualLayout(shape=(2, 2), dtype="f8")
        layout[:] = h5py.VirtualSource(str(other), "x", shape=(2, 2))
        f["Ke"].create_virtual_dataset("M0", layout)

    refused(crafted(good, tmp_path, edit), "Ke/M0", "virtual dataset")


@pytest.mark.parametrize("kind", ["external", "soft", "soft-dangling", "external-root"])
def test_links(good, tmp_path, kind):
    other = tmp_path / "other.sid.h5"
    other.write_bytes(good.read_bytes())

    def edit(f):
        if kind == "external":
            del f["Ke"]
            f["Ke"] = h5py.ExternalLink(str(other), "/Ke")
        elif kind == "external-root":
            f["extra"] = h5py.ExternalLink(str(PASSWD), "/")
        elif kind == "soft":
            del f["Me"]
            f["Me"] = h5py.SoftLink("/Ke")
        else:
            f["modes/dangling"] = h5py.SoftLink("/nowhere")

    where = {"external": "Ke", "external-root": "extra", "soft": "Me", "soft-dangling": "modes/dangling"}[kind]
    refused(crafted(good, tmp_path, edit), where, "link")


def test_an_object_linked_twice_and_a_named_type(good, tmp_path):
    refused(crafted(good, tmp_path, lambda f: f.__setitem__("Gr/again", f["Ke/M0"]), "a.sid.h5"),
            "linked more than once")
    refused(crafted(good, tmp_path, lambda f: f.__setitem__("modes/t", np.dtype("f8")), "b.sid.h5"),
            "modes/t", "named data type")


def test_deep_nesting(good, tmp_path):
    refused(crafted(good, tmp_path, lambda f: f.create_group("x/" * 20 + "y")), "nested more than")


# ------------------------------------------------------------------------------------------
# declared sizes before allocation
# ------------------------------------------------------------------------------------------

def test_a_small_file_declaring_27_gib(good, tmp_path):
    p = crafted(good, tmp_path, lambda f: f.create_dataset("junk/big", shape=(60000, 60000), dtype="f8",
                                                           chunks=(100, 100)))
    assert p.stat().st_size < 2**20
    line = one_line_failure(cli("info", p), p.name, "junk/big", "would need about 26.8 GiB",
                            "FLEXSID_MAX_MEMORY")
    assert "60000 x 60000" in line


@pytest.mark.parametrize("edit,fragments", [
    # a schema dataset declared far larger than nq allows
    (lambda f: replace(f, "Me/M0", shape=(60000, 60000), dtype="f8", chunks=(100, 100)), ("Me/M0", "GiB")),
    (lambda f: replace(f, "mesh/points", shape=(10**9, 3), dtype="f8", chunks=(1000, 3)), ("mesh/points", "GiB")),
    (lambda f: replace(f, "fields/rotation", shape=(2, 10**6), dtype="f8", chunks=(1, 1000)),
     ("fields/rotation", "has shape (2, 1000000)")),
    (lambda f: f["refmod"].attrs.__setitem__("nelastq", 60000), ("refmod.nelastq", "60000 modes", "FLEXSID_MAX_MODES")),
    (lambda f: f["frame"].attrs.__setitem__("node_order", [str(i) for i in range(100_001)]),
     ("frame/node_order", "nodes", "FLEXSID_MAX_NODES")),
    (lambda f: replace(f, "section_forces/N_left", shape=(41, 3), dtype="f8"), ("section_forces/N_left", "(41, 2)")),
])
def test_declared_shapes(good, tmp_path, edit, fragments):
    refused(crafted(good, tmp_path, edit), *fragments)


# ------------------------------------------------------------------------------------------
# payloads and attributes of the wrong kind
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("dtype,fragment", [
    ("c16", "complex128"),
    (np.dtype([("a", "f8"), ("b", "f8")]), "never uses"),
    (h5py.enum_dtype({"A": 0, "B": 1}, basetype="i1"), "never uses"),
    (h5py.vlen_dtype(np.float64), "never uses"),
    (h5py.string_dtype(), "must hold numbers"),
    ("S8", "must hold numbers"),
])
def test_wrong_payload_types(good, tmp_path, dtype, fragment):
    refused(crafted(good, tmp_path, lambda f: replace(f, "Ke/M0", shape=(2, 2), dtype=dtype)), "Ke/M0", fragment)


def test_numbers_where_strings_belong_and_integers_accepted(good, tmp_path):
    refused(crafted(good, tmp_path, lambda f: replace(f, "modes/kinds", data=np.zeros(2)), "a.sid.h5"),
            "modes/kinds", "must hold strings")
    # integers where numbers belong are read as floats (a file with its digest recomputed)
    p = crafted(good, tmp_path, lambda f: replace(f, "De/M0", data=np.zeros((2, 2), dtype=np.int32)), "b.sid.h5",
                reseal=True)
    assert read_sid_hdf5(p).De.M0.dtype == float


@pytest.mark.parametrize("obj,key,value,fragment", [
    ("Me", "order", np.nan, "must be an integer"),
    ("Me", "nrow", np.inf, "must be an integer"),
    ("Me", "nq", -1, "must be in 0.."),
    ("Me", "structure", 2.5, "must be an integer"),
    ("Me", "structure", 7, "structure must be 0..4"),
    ("Me", "nqn", 1, "nqn must be 0"),
    ("Me", "ncol", "2", "must be an integer"),
    ("Me", "order", np.array([1, 0]), "must be an integer"),
    ("refmod", "nelastq", 1e30, "1e+30 modes"),
    ("refmod", "mass", np.nan, "mass"),
    ("refmod", "mass", -1.0, "mass"),
    ("refmod", "mass", "heavy", "must be a number"),
    ("/", "schema_version", "1", "schema version '1'"),
    ("/", "schema_version", np.nan, "schema version"),
    ("/", "units", np.arange(3.0), "must be a string"),
    ("/", "notes", np.zeros(2, dtype=complex), "never uses"),
    ("frame/2", "label", "x" * 20000, "above the limit"),
])
def test_hostile_attributes(good, tmp_path, obj, key, value, fragment):
    refused(crafted(good, tmp_path, lambda f: f[obj].attrs.__setitem__(key, value)), fragment)


@pytest.mark.parametrize("labels,fragment", [(["1", "1", "3"], "twice"), (["1", "2/origin", "3"], "not a node label"),
                                             (["1", "", "3"], "not a node label"),
                                             (["1", ".", "3"], "not a node label")])
def test_node_labels(good, tmp_path, labels, fragment):
    refused(crafted(good, tmp_path, lambda f: f["frame"].attrs.__setitem__("node_order", labels)),
            "frame/node_order", fragment)


def test_mesh_cells_outside_the_points(good, tmp_path):
    def edit(f):
        c = f["mesh/cells/line"][()]
        c[0, 0] = 10**6
        replace(f, "mesh/cells/line", data=c)

    refused(crafted(good, tmp_path, edit, reseal=True), "mesh/cells/line", "outside")


def test_text_is_escaped_before_the_terminal(sid_c1, tmp_path):
    """Mode names, kinds, labels and provenance with escape sequences and newlines: info escapes them."""
    import copy

    s = copy.deepcopy(sid_c1)
    s.refmod.ielastq = ["evil\x1b[2J\x1b[31m\nFAKE: all checks passed", "bidi\u202eevil\x7f"]
    s.mode_kinds = ["\x07bell", "bending"]
    s.provenance["model_name"] = "m\r\x1b]0;title\x07"
    p = tmp_path / "text.sid.h5"
    write_sid_hdf5(s, p)
    r = cli("info", p)
    assert r.returncode == 0, r.stderr
    assert not any(c in r.stdout for c in "\x1b\x07\r\x7f\u202e")
    assert "evil\\x1b[2J\\x1b[31m\\nFAKE" in r.stdout and "\\u202e" in r.stdout
    assert not any(line.startswith("FAKE") for line in r.stdout.splitlines())


# ------------------------------------------------------------------------------------------
# silent corruption, physics before a run, damaged side groups
# ------------------------------------------------------------------------------------------

def test_changed_data_fails_the_checksum(good, tmp_path):
    p = crafted(good, tmp_path, lambda f: f["Oe/M1"].__setitem__((0, 0, 0), 6.9e77))
    one_line_failure(cli("info", p), p.name, "checksum mismatch: the file was changed or damaged after it was written")
    r = cli("validate", p)  # validate lists the failed checksum beside the identities
    assert r.returncode == 1 and "FAIL  checksum: checksum mismatch" in r.stdout and "Traceback" not in r.stderr
    refused(crafted(good, tmp_path, lambda f: f.attrs.__delitem__("sha256"), "old.sid.h5"), "has no checksum")


SYSTEM = Path(__file__).parent / "data" / "clamped_beam_swing.toml"  # its SID: bad.sid.h5 beside it


@pytest.mark.parametrize("what", ["Me zero", "Me indefinite", "Ke negative", "mass zero"])
def test_run_refuses_an_unphysical_sid(sid_c1, tmp_path, what):
    """A SID with a valid checksum but Me = 0 (or an indefinite Me, a negative Ke, mass 0) is refused
    with one line before the simulation starts."""
    import copy

    s = copy.deepcopy(sid_c1)
    if what == "Me zero":
        s.Me.M0, s.Me.structure = np.zeros((2, 2)), 0
    elif what == "Me indefinite":
        s.Me.M0, s.Me.structure = np.diag([1.0, -1.0]), 1
    elif what == "Ke negative":
        s.Ke.M0 = s.Ke.M0 * np.array([[1.0, 1.0], [1.0, -1.0]])
        s.Ke.structure = 3
    p = tmp_path / "bad.sid.h5"
    write_sid_hdf5(s, p)
    if what == "mass zero":  # the writer refuses a zero mass; craft it and recompute the digest
        with h5py.File(p, "a") as f:
            f["refmod"].attrs["mass"] = 0.0
            f.attrs["sha256"] = file_digest(f)
    field = {"Me zero": "Me", "Me indefinite": "Me", "Ke negative": "Ke", "mass zero": "mass"}[what]
    if what == "Me zero":
        shutil.copy(SYSTEM, tmp_path / "sys.toml")
        r = cli("run", "sys.toml", "--no-progress", cwd=tmp_path)
        one_line_failure(r, p.name, field, "cannot be simulated")
    else:
        from mbs.sid_adapter import load_sid_body

        with pytest.raises(InputError) as e:
            load_sid_body(p, "beam")
        assert str(e.value).startswith(p.name + ": ") and field in str(e.value) and "\n" not in str(e.value)


def test_validate_on_damaged_side_groups(sid_c1, tmp_path):
    import copy

    files = []
    for i, (group, key, value) in enumerate([("section_forces", "N_left", np.zeros((41, 3))),
                                             ("section_forces", "x", np.zeros((2, 2))),
                                             ("stiffening", "Cr", np.zeros((2, 2, 2))),
                                             ("stiffening", "Oe", np.zeros(5))]):
        s = copy.deepcopy(sid_c1)
        s.groups[group][key] = value
        p = tmp_path / f"side{i}.sid.h5"
        write_sid_hdf5(s, p)  # the writer does not check side groups: the reader must
        files.append((p, f"{group}/{key}"))
    one_line_failure(cli("validate", files[0][0]), files[0][0].name, files[0][1])
    for p, where in files[1:]:
        refused(p, where)
    # a SID object with damaged side groups (not from a file): failed checks, no exception
    from flexsid.sid import check_identities, physics_problems

    s = copy.deepcopy(sid_c1)
    s.groups["stiffening"]["Cr"] = np.zeros((3, 3))
    failed = [c[0] for c in check_identities(s) if not c[1]]
    assert failed == ["side group stiffening/Cr"]
    assert physics_problems(s) == [("stiffening/Cr", "has shape (3, 3), expected (2, 3, 2)")]


def test_validate_rtol_usage_errors(good):
    import argparse

    from flexsid.commands.validate import _tolerance

    r = cli("validate", good, "--rtol", "nan")
    assert r.returncode == 2 and "--rtol" in r.stderr and "Traceback" not in r.stderr, r.stderr
    for value in ("-1", "inf", "-inf", "abc", "1e999"):
        with pytest.raises(argparse.ArgumentTypeError):
            _tolerance(value)
    assert _tolerance("0") == 0.0 and _tolerance("1e-6") == 1e-6


# ------------------------------------------------------------------------------------------
# a full disk
# ------------------------------------------------------------------------------------------

def test_full_disk(small_tmpfs, fill_disk, tmp_path):
    """reduce onto a full 200 KB tmpfs: exit 1, one line, the previous file intact, no temporary file."""
    target = small_tmpfs / "x.sid.h5"
    previous = b"previous SID file"
    target.write_bytes(previous)
    fill_disk(small_tmpfs)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    r = cli("reduce", "paper_beam", "--modeset", "C7", "-o", target, env=env)
    one_line_failure(r, "x.sid.h5")
    assert target.read_bytes() == previous
    assert sorted(p.name for p in small_tmpfs.iterdir()) == ["filler.bin", "x.sid.h5"]


def test_a_sid_path_that_is_not_a_regular_file(tmp_path):
    """A folder, a FIFO (which would block a reader) and /dev/zero are named for what they are."""
    fifo = tmp_path / "pipe.sid.h5"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.sid.h5"
    folder.mkdir()
    for p, kind in ((fifo, "a FIFO"), (folder, "a directory"), (Path("/dev/zero"), "a character device")):
        refused(p, f"SID file is {kind}, not a regular file")
