"""SID files in HDF5 (docs/sid-hdf5.md): the writer and the reader, registered as the format ``hdf5``.

The writer builds the whole HDF5 image in memory, seals it with a SHA-256 digest over every
dataset and attribute (root attribute ``sha256``) and hands the bytes to
:func:`flexsid.atomic.write_bytes`, so a full disk is a plain ``OSError`` and never a crash
inside HDF5.

The reader treats a file as hostile data. In this order, each step before the next:

1. every link and object is inspected without reading data: soft, external and user-defined
   links, objects linked twice, named data types, external raw storage, virtual datasets and data
   types a SID never uses (complex, compound, enum, vlen, references) are refused; every dataset's
   declared size is checked against :func:`flexsid.limits.check_memory`;
2. attributes (sizes, orders, counts) and the declared shape and data type of every dataset the
   schema knows are checked against nq (``refmod/nelastq``) and the node count;
3. the data is read and the digest verified ("checksum mismatch" when a bit changed);
4. the SID is built and its values checked (:meth:`flexsid.sid.SID.check`).

Every refusal is one :class:`flexsid.errors.InputError` naming the file and the HDF5 path.
"""

from __future__ import annotations

import copy
import hashlib
import io
import json
import os
import stat
from collections import OrderedDict
from pathlib import Path

import numpy as np

from .errors import InputError
from .schema import file_kind
from .sid import (BODY_OBJECTS, CONVENTIONS, GROUP_FIELDS, GROUP_INERTIA, GROUP_MESH, GROUP_MODES, GROUP_SECTION_FORCES,
                  GROUP_STIFFENING, GROUP_STRESS_POINTS, M1_INDEX_ORDER, NODE_OBJECTS, OE_COLUMNS, REQUIRED_CONVENTIONS, SCHEMA_FORMAT,
                  SCHEMA_VERSION, SID, SIDE_GROUPS, Refmod, SIDNode, SIDSchemaError, Taylor, printable,
                  register_format)

DIGEST_ATTR = "sha256"
NAME_LIMIT = 10_000  # characters of a node label, mode name, kind or load name
TEXT_LIMIT = 1_000_000  # characters of a convention, provenance or side-group attribute
MAX_OBJECTS = 1_000_000  # groups and datasets in one file
MAX_DEPTH = 16
VLEN_BYTES = 64  # memory estimate [bytes] per variable-length string element
STRING_DATASETS = {"refmod/ielastq", f"{GROUP_MODES}/kinds", f"{GROUP_MODES}/names", f"{GROUP_MODES}/types",
                   f"{GROUP_MODES}/groups", f"{GROUP_STIFFENING}/loads", f"{GROUP_STRESS_POINTS}/labels"}
TAYLOR_KEYS = ("order", "nrow", "ncol", "nq", "nqn", "structure")
NODE_SHAPES = {"origin": (3, 1), "AP": (3, 3), "sigma": (6, 1)}  # phi, psi: (3, nq)


# ------------------------------------------------------------------------------------------
# the digest: a canonical serialisation of every dataset and attribute
# ------------------------------------------------------------------------------------------

def _put(h, tag: bytes, payload: bytes) -> None:
    h.update(tag + len(payload).to_bytes(8, "little") + payload)


def _text_bytes(v) -> bytes:
    return bytes(v) if isinstance(v, (bytes, np.bytes_)) else str(v).encode("utf-8", "surrogatepass")


def _put_value(h, v) -> None:
    """A value as h5py returns it (str, bytes, numpy scalar or array) into the digest."""
    if isinstance(v, (str, bytes, np.str_, np.bytes_)):
        _put(h, b"s", _text_bytes(v))
        return
    a = np.asarray(v)
    _put(h, b"h", f"{a.shape}".encode())
    if a.dtype.kind in "OSU":
        _put(h, b"S", b"".join(len(b).to_bytes(8, "little") + b for b in map(_text_bytes, a.ravel().tolist())))
    else:
        a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
        _put(h, b"t", a.dtype.str.encode())
        _put(h, b"n", a.tobytes())


def _digest(objects: dict, attrs: dict, values: dict) -> str:
    """SHA-256 (hex) over every group's and dataset's path and attributes and every dataset's data
    type, shape and values, in path order (components compared in turn); the root attribute
    ``sha256`` is left out. ``objects``: path -> h5py object ("" the root); ``attrs``: path ->
    {name: value}; ``values``: dataset path -> array."""
    import h5py

    h = hashlib.sha256()
    h.update(b"flexsid SID digest 1")
    for path in sorted(objects, key=lambda q: q.split("/") if q else []):
        obj = objects[path]
        is_group = isinstance(obj, h5py.Group)
        _put(h, b"G" if is_group else b"D", path.encode("utf-8", "surrogatepass"))
        if not is_group:
            _put(h, b"T", obj.dtype.str.encode())
            _put_value(h, values[path])
        for key in sorted(attrs[path]):
            if path == "" and key == DIGEST_ATTR:
                continue
            _put(h, b"a", key.encode("utf-8", "surrogatepass"))
            _put_value(h, attrs[path][key])
    return h.hexdigest()


def file_digest(f) -> str:
    """The digest (:func:`_digest`) of an open, trusted h5py file: what the writer stores as ``sha256``."""
    import h5py

    objects = {"": f}
    f.visititems(lambda name, obj: objects.__setitem__(name, obj))
    attrs = {p: {k: o.attrs[k] for k in o.attrs} for p, o in objects.items()}
    values = {p: o[()] for p, o in objects.items() if isinstance(o, h5py.Dataset)}
    return _digest(objects, attrs, values)


# ------------------------------------------------------------------------------------------
# writer
# ------------------------------------------------------------------------------------------

def _str_array(values) -> np.ndarray:
    import h5py

    return np.array([str(v) for v in values], dtype=h5py.string_dtype())


def _write_taylor(group, t: Taylor) -> None:
    for key in TAYLOR_KEYS:
        group.attrs[key] = int(getattr(t, key))
    group.create_dataset("M0", data=np.asarray(t.M0, dtype=float))
    if t.order >= 1:
        ds = group.create_dataset("M1", data=np.asarray(t.M1, dtype=float))
        ds.attrs["index_order"] = M1_INDEX_ORDER


def _group_name(label: str) -> str:
    """A node label as an HDF5 group name ('/' is the only character HDF5 names cannot hold)."""
    if not str(label) or "/" in str(label) or str(label) in (".", "..") or "\0" in str(label):
        raise SIDSchemaError(f"frame/{printable(label)}", "a node label must be non-empty and hold no '/' or NUL")
    return str(label)


def sid_image(sid: SID) -> bytes:
    """The SID file (HDF5, sealed with its ``sha256`` digest) as bytes; ``sid`` is checked first."""
    import h5py

    sid.check()
    conv = {**CONVENTIONS, **sid.conventions}
    conv.pop(DIGEST_ATTR, None)
    missing = [k for k in REQUIRED_CONVENTIONS if k not in conv]
    if missing:
        raise SIDSchemaError("conventions", f"missing {', '.join(missing)}")
    bio = io.BytesIO()
    with h5py.File(bio, "w", track_order=True) as f:
        f.attrs["format"] = SCHEMA_FORMAT
        f.attrs["schema_version"] = SCHEMA_VERSION
        for k, v in conv.items():
            f.attrs[k] = str(v)
        g = f.create_group("refmod")
        g.attrs["mass"] = float(sid.refmod.mass)
        g.attrs["nelastq"] = int(sid.refmod.nelastq)
        g.create_dataset("ielastq", data=_str_array(sid.refmod.ielastq))
        fr = f.create_group("frame", track_order=True)
        fr.attrs["node_order"] = _str_array(sid.frames)
        for label, node in sid.frames.items():
            ng = fr.create_group(_group_name(label), track_order=True)
            ng.attrs["label"] = str(label)
            ng.attrs["rframe"] = str(node.rframe)
            for oname, t in node.objects().items():
                _write_taylor(ng.create_group(oname), t)
        for name in BODY_OBJECTS:
            _write_taylor(f.create_group(name), getattr(sid, name))
        m = f.create_group(GROUP_MODES)
        if sid.frequencies_hz is not None:
            m.create_dataset("frequencies_hz", data=np.asarray(sid.frequencies_hz, dtype=float))
        if sid.mode_kinds is not None:
            m.create_dataset("kinds", data=_str_array(sid.mode_kinds))
        if sid.mode_names is not None:
            m.create_dataset("names", data=_str_array(sid.mode_names))
        p = f.create_group("provenance")
        for k, v in sid.provenance.items():
            p.attrs[k] = v if isinstance(v, str) else json.dumps(v)
        if sid.mesh is not None:
            mg = f.create_group(GROUP_MESH)
            mg.create_dataset("points", data=np.asarray(sid.mesh["points"], dtype=float))
            cg = mg.create_group("cells")
            for ctype, conn in sid.mesh.get("cells", {}).items():
                cg.create_dataset(ctype, data=np.asarray(conn, dtype=np.int64))
        if sid.fields:
            fg = f.create_group(GROUP_FIELDS)
            fg.attrs["index_order"] = "mode, point, component"
            for k, v in sid.fields.items():
                fg.create_dataset(k, data=np.asarray(v))
        for gname, data in sid.groups.items():
            gg = f.require_group(gname)
            for k, v in data.items():
                if isinstance(v, str):
                    gg.attrs[k] = v
                else:
                    arr = np.asarray(v)
                    gg.create_dataset(k, data=_str_array(arr.ravel()) if arr.dtype.kind in "UO" else arr)
        f.attrs[DIGEST_ATTR] = file_digest(f)
    return bio.getvalue()


def write_sid_hdf5(sid: SID, path) -> Path:
    """Write ``sid`` to ``path`` (HDF5, schema docs/sid-hdf5.md) atomically; returns the path.

    A file system that is full or read-only ends in an InputError naming the file; the previous
    file is left as it was.
    """
    from .atomic import write_bytes

    image = sid_image(sid)
    try:
        write_bytes(path, image)
    except OSError as exc:
        raise InputError(f"cannot be written: {exc.strerror or exc}", file=str(path)) from None
    return Path(path)


# ------------------------------------------------------------------------------------------
# reader
# ------------------------------------------------------------------------------------------

def _shown(v, limit: int = 80) -> str:
    """A value from the file for a message: repr-escaped, at most ``limit`` characters."""
    if isinstance(v, np.generic):
        v = v.item()
    return printable(repr(v), limit)


def _dtype_class(dt) -> str | None:
    """'str', 'int', 'float' for the data types a SID file uses, None for all others."""
    import h5py

    if h5py.check_string_dtype(dt) is not None:
        return "str"
    if h5py.check_enum_dtype(dt) is not None or h5py.check_vlen_dtype(dt) is not None:
        return None
    if dt.fields is not None or dt.subdtype is not None:
        return None
    return {"f": "float", "i": "int", "u": "int"}.get(dt.kind)


class _Reader:
    """Reads one SID file, turning every problem into an InputError that names file and place."""

    def __init__(self, f, path: str):
        self.f = f
        self.path = path
        self.datasets: dict = {}  # path -> h5py.Dataset, every dataset of the file
        self.values: dict = {}  # dataset path -> array read
        self.objects: dict = {"": f}  # path -> h5py object
        self.attrs: dict = {}  # path -> {name: value}

    def fail(self, where: str | None, message: str):
        raise InputError(message, file=self.path, field=None if where is None else printable(where, 200))

    # step 1: links, objects, storage, data types, declared sizes; no data read
    def inspect(self) -> None:
        import h5py
        from h5py import h5l, h5o

        from .limits import check_memory

        total, count = 0.0, 0
        stack = [("", self.f, 0)]
        while stack:
            path, g, depth = stack.pop()
            self._attr_types(g, path)
            if depth >= MAX_DEPTH:
                self.fail(path, f"is nested more than {MAX_DEPTH} groups deep")
            for name in g:
                p = f"{path}/{name}" if path else name
                count += 1
                if count > MAX_OBJECTS:
                    self.fail(None, f"holds more than {MAX_OBJECTS} objects")
                kind = g.id.links.get_info(name.encode("utf-8", "surrogatepass")).type
                if kind == h5l.TYPE_SOFT:
                    self.fail(p, "is a soft link; a SID file holds no links")
                if kind == h5l.TYPE_EXTERNAL:
                    self.fail(p, "is an external link to another file; a SID file is data, never a pointer")
                if kind != h5l.TYPE_HARD:
                    self.fail(p, "is a user-defined link; a SID file holds no links")
                obj = g[name]
                if h5o.get_info(obj.id).rc != 1:
                    self.fail(p, "is linked more than once; a SID file holds every object once")
                self.objects[p] = obj
                if isinstance(obj, h5py.Group):
                    stack.append((p, obj, depth + 1))
                    continue
                if not isinstance(obj, h5py.Dataset):
                    self.fail(p, "is a named data type; a SID file holds groups and datasets only")
                self._storage(obj, p)
                cls = _dtype_class(obj.dtype)
                if cls is None:
                    self.fail(p, f"has the data type {_shown(str(obj.dtype))}, which a SID file never uses")
                if obj.shape is None:
                    self.fail(p, "has no data space (an empty dataset)")
                size = float(np.prod(obj.shape, dtype=float))
                nbytes = size * (VLEN_BYTES if obj.dtype.kind == "O" else obj.dtype.itemsize)
                check_memory(nbytes, f"a dataset declared {' x '.join(map(str, obj.shape)) or 'scalar'} "
                             f"{obj.dtype.name if obj.dtype.kind != 'O' else 'strings'}", file=self.path,
                             field=printable(p, 200))
                total += nbytes
                self.datasets[p] = obj
                self._attr_types(obj, p)
        check_memory(total, f"the {len(self.datasets)} datasets of the file", file=self.path)

    def _storage(self, ds, p: str) -> None:
        import h5py

        dcpl = ds.id.get_create_plist()
        if dcpl.get_layout() == h5py.h5d.VIRTUAL:
            self.fail(p, "is a virtual dataset (data in other files); a SID file is data, never a pointer")
        if dcpl.get_external_count() > 0:
            self.fail(p, "stores its data in an external file; a SID file is data, never a pointer")

    def _attr_types(self, obj, p: str) -> None:
        """Check every attribute's data type and space, then read it (attributes live in the file)."""
        out = {}
        for key in obj.attrs:
            aid = obj.attrs.get_id(key)
            if _dtype_class(aid.dtype) is None:
                self.fail(p or "/", f"attribute {_shown(key)} has the data type {_shown(str(aid.dtype))}, "
                                    "which a SID file never uses")
            if aid.shape is None:
                self.fail(p or "/", f"attribute {_shown(key)} has no data space")
            try:
                out[key] = obj.attrs[key]
            except (OSError, RuntimeError, ValueError, TypeError) as exc:
                self.fail(p or "/", f"attribute {_shown(key)} cannot be read (damaged file): "
                                    f"{printable(str(exc), 120)}")
        self.attrs[p] = out

    # step 2 helpers: attributes and declared shapes
    def group(self, name: str):
        import h5py

        obj = self.f.get(name)
        if obj is None:
            self.fail(name, "is missing")
        if not isinstance(obj, h5py.Group):
            self.fail(name, "must be a group")
        return obj

    def attrs_of(self, obj) -> dict:
        """The attributes of an inspected object, as read in step 1."""
        return self.attrs[obj.name.lstrip("/")]

    def attr(self, g, key: str, where: str):
        a = self.attrs_of(g)
        if key not in a:
            self.fail(where, f"lacks the attribute {key!r}")
        return a[key]

    def attr_int(self, g, key: str, where: str, lo: int = 0, hi: int | None = None) -> int:
        v = self.attr(g, key, where)
        if isinstance(v, np.ndarray) and v.shape in ((), (1,)) and v.dtype.kind in "fiu":
            v = v.reshape(())[()]
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            self.fail(where, f"attribute {key!r} must be an integer, got {_shown(v)}")
        fv = float(v)
        if not np.isfinite(fv) or fv != np.floor(fv):
            self.fail(where, f"attribute {key!r} must be an integer, got {_shown(v)}")
        iv = int(v)
        if iv < lo or (hi is not None and iv > hi):
            self.fail(where, f"attribute {key!r} must be in {lo}..{hi if hi is not None else ''}, got {iv}")
        return iv

    def attr_float(self, g, key: str, where: str) -> float:
        v = self.attr(g, key, where)
        if isinstance(v, np.ndarray) and v.shape in ((), (1,)) and v.dtype.kind in "fiu":
            v = v.reshape(())[()]
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            self.fail(where, f"attribute {key!r} must be a number, got {_shown(v)}")
        return float(v)

    def text(self, v, where: str, limit: int = TEXT_LIMIT) -> str:
        """A string from the file (str, bytes or a numeric scalar), at most ``limit`` characters."""
        if isinstance(v, np.ndarray) and v.shape == ():
            v = v[()]
        if isinstance(v, (bytes, np.bytes_)):
            try:
                v = bytes(v).decode("utf-8")
            except UnicodeDecodeError:
                self.fail(where, "is not valid UTF-8 text")
        elif isinstance(v, (np.integer, np.floating, int, float)) and not isinstance(v, (bool, np.bool_)):
            v = str(v.item() if isinstance(v, np.generic) else v)
        elif not isinstance(v, str):
            self.fail(where, f"must be a string, got {_shown(v)}")
        if len(v) > limit:
            self.fail(where, f"is {len(v)} characters long, above the limit of {limit}")
        return str(v)

    def text_list(self, v, where: str, limit: int = NAME_LIMIT) -> list[str]:
        arr = np.asarray(v, dtype=object) if not isinstance(v, (str, bytes)) else np.array([v], dtype=object)
        if arr.ndim > 1:
            self.fail(where, f"must be a list of strings, got shape {arr.shape}")
        return [self.text(a, where, limit) for a in np.atleast_1d(arr).tolist()]

    def expect(self, path: str, shape: tuple, kind: str, where: str | None = None) -> None:
        """Check a dataset's declared shape (None: any length) and data type class before it is read."""
        ds = self.datasets.get(path)
        if ds is None:
            self.fail(path, "is missing")
        cls = _dtype_class(ds.dtype)
        want = {"num": ("float", "int"), "int": ("int",), "str": ("str",)}[kind]
        if cls not in want:
            what = {"num": "numbers", "int": "integers", "str": "strings"}[kind]
            self.fail(path, f"must hold {what}, holds {cls or _shown(str(ds.dtype))}")
        if len(ds.shape) != len(shape) or any(s is not None and s != d for s, d in zip(shape, ds.shape)):
            shown = tuple("n" if s is None else s for s in shape)
            self.fail(where or path, f"has shape {ds.shape}, expected {shown}".replace("'", ""))

    def taylor_spec(self, g, where: str, shape: tuple[int, int], nq: int) -> dict:
        ints = {k: self.attr_int(g, k, where, 0, 2**31) for k in TAYLOR_KEYS}
        if ints["order"] not in (0, 1):
            self.fail(where, f"order must be 0 or 1, got {ints['order']}")
        if ints["structure"] > 4:
            self.fail(where, f"structure must be 0..4, got {ints['structure']}")
        if ints["nqn"] != 0:
            self.fail(where, f"nqn must be 0 (no higher-order terms), got {ints['nqn']}")
        m0 = f"{where}/M0"
        if m0 not in self.datasets:
            self.fail(m0, "is missing")
        declared = self.datasets[m0].shape
        if declared != (ints["nrow"], ints["ncol"]):
            self.fail(where, f"M0 has shape {declared}, nrow x ncol is {(ints['nrow'], ints['ncol'])}")
        if (ints["nrow"], ints["ncol"]) != tuple(shape):
            self.fail(where, f"must be {shape[0]} x {shape[1]}, got {ints['nrow']} x {ints['ncol']}")
        if ints["nq"] != nq and not (ints["order"] == 0 and ints["nq"] == 0):
            self.fail(where, f"nq is {ints['nq']}, the body has {nq} elastic coordinates")
        self.expect(m0, shape, "num")
        if ints["order"] >= 1:
            m1 = f"{where}/M1"
            if m1 not in self.datasets:
                self.fail(where, "order is 1 but M1 is missing")
            if self.datasets[m1].shape != (*shape, ints["nq"]):
                self.fail(where, f"M1 has shape {self.datasets[m1].shape}, expected {(*shape, ints['nq'])}")
            self.expect(m1, (*shape, ints["nq"]), "num")
            order = self.attrs_of(self.datasets[m1]).get("index_order", None)
            if order is not None and self.text(order, m1, 200) != M1_INDEX_ORDER:
                self.fail(m1, f"has index order {_shown(order)}; this reader needs {M1_INDEX_ORDER!r}")
        ints["where"] = where
        return ints

    # step 3: read and verify
    def read_all(self) -> None:
        for p, ds in self.datasets.items():
            try:
                self.values[p] = ds[()]
            except (OSError, RuntimeError, ValueError, TypeError) as exc:
                self.fail(p, f"cannot be read (damaged or truncated file): {printable(str(exc), 120)}")

    def digest_problem(self) -> str | None:
        """None when the stored digest matches, else what is wrong."""
        if DIGEST_ATTR not in self.attrs[""]:
            return ("has no checksum (root attribute 'sha256'): it was not written by this flexsid, "
                    "or by one older than the checksum")
        stored = self.attrs[""][DIGEST_ATTR]
        if not isinstance(stored, str) or len(stored) != 64:
            return "checksum mismatch: the file was changed or damaged after it was written"
        if _digest(self.objects, self.attrs, self.values) != stored:
            return "checksum mismatch: the file was changed or damaged after it was written"
        return None

    # step 4 helpers: build from the values read
    def floats(self, p: str) -> np.ndarray:
        return np.asarray(self.values[p], dtype=float)

    def taylor(self, spec: dict) -> Taylor:
        w = spec["where"]
        M1 = self.floats(f"{w}/M1") if spec["order"] >= 1 else None
        return Taylor(spec["order"], spec["nrow"], spec["ncol"], spec["nq"], spec["nqn"], spec["structure"],
                      self.floats(f"{w}/M0"), M1)


def _node_label(r: _Reader, label: str) -> str:
    if not label or "/" in label or label in (".", "..") or "\0" in label:
        r.fail("frame/node_order", f"holds {_shown(label)}, which is not a node label (empty, '/', '.', NUL)")
    return label


def _regular_file(path: str) -> None:
    """Refuse a SID path that is missing or not a regular file (a folder, device, FIFO)."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        raise InputError("SID file not found", file=path) from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"SID file is {file_kind(st.st_mode)}, not a regular file", file=path)


def read_sid_hdf5(path) -> SID:
    """Read and validate a SID file; a damaged, truncated, foreign, hostile or wrong-version file
    raises :class:`flexsid.errors.InputError` naming the file and what is wrong."""
    sid, problem = read_sid_hdf5_checked(path)
    if problem:
        raise InputError(problem, file=str(path))
    return sid


# SIDs read cleanly in this process, by the SHA-256 of the file's bytes and the FLEXSID_* limits: a
# system of ten bodies of one SID, or a study running a hundred cases, checks a file once
_READ_CACHE: OrderedDict = OrderedDict()
READ_CACHE_ENTRIES = 16
READ_CACHE_MAX_BYTES = 64 * 2**20


def _bytes_key(path: str) -> tuple | None:
    """(SHA-256 of the file's bytes, the FLEXSID_* environment) or None for a file too large to key."""
    try:
        if os.stat(path).st_size > READ_CACHE_MAX_BYTES:
            return None
        with open(path, "rb") as fh:
            digest = hashlib.sha256(fh.read(READ_CACHE_MAX_BYTES + 1)).hexdigest()
    except OSError:
        return None
    return digest, tuple(sorted((k, v) for k, v in os.environ.items() if k.startswith("FLEXSID_")))


def read_sid_hdf5_checked(path) -> tuple[SID, str | None]:
    """:func:`read_sid_hdf5`, except that a checksum problem is returned (second item) instead of
    raised, for ``flexsid validate`` to report beside the other checks. Everything else is refused.

    A file whose bytes (and limits) match one read cleanly before in this process is not checked
    again: the result is a copy of that read. The key is taken before and after the read; a file
    that changed meanwhile is not remembered."""
    path = str(path)
    _regular_file(path)
    key = _bytes_key(path)
    if key is not None and key in _READ_CACHE:
        _READ_CACHE.move_to_end(key)
        return copy.deepcopy(_READ_CACHE[key]), None
    sid, problem = _read_checked(path)
    if problem is None and key is not None and _bytes_key(path) == key:
        _READ_CACHE[key] = copy.deepcopy(sid)
        while len(_READ_CACHE) > READ_CACHE_ENTRIES:
            _READ_CACHE.popitem(last=False)
    return sid, problem


def _read_checked(path: str) -> tuple[SID, str | None]:
    """The read behind :func:`read_sid_hdf5_checked`, every check made."""
    import h5py

    try:
        f = h5py.File(path, "r")
    except (OSError, RuntimeError, ValueError) as exc:
        raise InputError("is not a readable HDF5 file (damaged, truncated or another format): "
                         f"{printable(str(exc), 160)}", file=path) from None
    try:
        with f:
            r = _Reader(f, path)
            specs = _declared(r)
            r.read_all()
            # HDF5's own walk over every object header (their metadata checksums): damage in a
            # structure the reads above did not need still marks the file as damaged
            h5py.h5o.visit(f.id, lambda name: None)
            problem = r.digest_problem()
            try:
                sid = _build(r, specs)
            except InputError:
                if problem:
                    raise InputError(problem, file=path) from None
                raise
    except InputError:
        raise
    except (OSError, RuntimeError, KeyError, ValueError, TypeError, IndexError, AttributeError, OverflowError,
            UnicodeError) as exc:  # h5py on a damaged file: report, never a traceback
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"is damaged or not a valid SID file ({type(exc).__name__}: {printable(msg, 160)})",
                         file=path) from None
    try:
        sid.check()
    except SIDSchemaError as exc:
        if problem:
            raise InputError(problem, file=path) from None
        raise InputError(str(exc).split(": ", 1)[1], file=path, field=printable(exc.where, 200)) from None
    return sid, problem


def _declared(r: _Reader) -> dict:
    """Steps 1 and 2: inspect the file and check every attribute and declared shape; nothing read."""
    from .limits import check_count

    f = r.f
    fmt = f.attrs.get("format")
    if fmt is None or not isinstance(fmt, str) or fmt != SCHEMA_FORMAT:
        r.fail(None, f"is not a flexsid SID file: root attribute 'format' is {_shown(fmt)}, "
                     f"expected {SCHEMA_FORMAT!r}")
    r.inspect()
    root = r.attrs[""]
    if "schema_version" not in root:
        r.fail(None, "has no root attribute 'schema_version'")
    version = root["schema_version"]
    shown = version.item() if isinstance(version, np.generic) else version
    if (not isinstance(shown, (int, float)) or isinstance(shown, bool) or not np.isfinite(shown)
            or shown != SCHEMA_VERSION):
        r.fail(None, f"has SID schema version {_shown(shown)}; this flexsid reads version {SCHEMA_VERSION}")
    conventions = {}
    for k, v in root.items():
        if k not in ("format", "schema_version", DIGEST_ATTR):
            conventions[str(k)] = r.text(v, f"attribute {k}")
    for k in REQUIRED_CONVENTIONS:
        if k not in conventions:
            r.fail(None, f"lacks the root attribute {k!r}")
    if conventions["m1_index_order"] != M1_INDEX_ORDER:
        r.fail(None, f"stores M1 as {_shown(conventions['m1_index_order'])}; this reader needs {M1_INDEX_ORDER!r}")
    if conventions["oe_column_order"].replace(" ", "") != ",".join(OE_COLUMNS):
        r.fail(None, f"has Oe columns {_shown(conventions['oe_column_order'])}; expected {', '.join(OE_COLUMNS)}")

    g = r.group("refmod")
    mass = r.attr_float(g, "mass", "refmod")
    if not (np.isfinite(mass) and mass > 0):
        r.fail("refmod.mass", f"must be a positive number, got {_shown(mass)}")
    nq = r.attr_int(g, "nelastq", "refmod", 0, None)
    check_count(nq, "modes", file=r.path, field="refmod.nelastq")
    if "refmod/ielastq" not in r.datasets:
        r.fail("refmod/ielastq", "is missing")
    shape = r.datasets["refmod/ielastq"].shape
    if len(shape) != 1 or shape[0] != nq:
        r.fail("refmod.ielastq", f"has {shape[0] if len(shape) == 1 else shape} names for {nq} coordinates")
    r.expect("refmod/ielastq", (nq,), "str")

    fr = r.group("frame")
    if "node_order" in r.attrs_of(fr):
        order = r.text_list(r.attrs_of(fr)["node_order"], "frame/node_order")
    else:
        order = [str(k) for k in fr]
    check_count(len(order), "nodes", file=r.path, field="frame/node_order")
    if len(set(order)) != len(order):
        r.fail("frame/node_order", "lists a node twice")
    nodes = {}
    for label in order:
        _node_label(r, label)
        where = f"frame/{label}"
        if label not in fr:
            r.fail(where, "is listed in node_order but missing")
        ng = r.group(where)
        na = r.attrs_of(ng)
        spec = {"label": r.text(na.get("label", label), f"{where}.label", NAME_LIMIT),
                "rframe": r.text(na.get("rframe", "body ref"), f"{where}.rframe", NAME_LIMIT), "objects": {}}
        for oname in NODE_OBJECTS:
            if oname in ng:
                r.group(f"{where}/{oname}")
                spec["objects"][oname] = r.taylor_spec(ng[oname], f"{where}/{oname}",
                                                       NODE_SHAPES.get(oname, (3, nq)), nq)
            elif oname != "sigma":
                r.fail(f"{where}/{oname}", "is missing")
        nodes[label] = spec

    shapes = {"mdCM": (3, 1), "J": (3, 3), "Ct": (nq, 3), "Cr": (nq, 3), "Me": (nq, nq), "Gr": (3, 3 * nq),
              "Ge": (nq, 3 * nq), "Oe": (nq, 6), "ksigma": (nq, 1), "Ke": (nq, nq), "De": (nq, nq)}
    body = {name: r.taylor_spec(r.group(name), name, shapes[name], nq) for name in BODY_OBJECTS}

    extras = {}
    if GROUP_MODES in f:
        r.group(GROUP_MODES)
        for key, kind in (("frequencies_hz", "num"), ("kinds", "str"), ("names", "str")):
            if f"{GROUP_MODES}/{key}" in r.datasets:
                r.expect(f"{GROUP_MODES}/{key}", (nq,), kind)
                extras[key] = kind
    provenance = {}
    if "provenance" in f:
        pg = r.group("provenance")
        provenance = {str(k): r.text(v, f"provenance.{k}") for k, v in r.attrs_of(pg).items()}

    npoints = None
    cells = []
    if GROUP_MESH in f:
        r.group(GROUP_MESH)
        r.expect(f"{GROUP_MESH}/points", (None, 3), "num")
        npoints = r.datasets[f"{GROUP_MESH}/points"].shape[0]
        if f"{GROUP_MESH}/cells" in f:
            cg = r.group(f"{GROUP_MESH}/cells")
            for k in cg:
                p = f"{GROUP_MESH}/cells/{k}"
                if p not in r.datasets:
                    r.fail(p, "must be a dataset")
                r.text(k, p, 200)
                r.expect(p, (None, None), "int")
                cells.append(k)
    fields = []
    if GROUP_FIELDS in f:
        fg = r.group(GROUP_FIELDS)
        for k in fg:
            p = f"{GROUP_FIELDS}/{k}"
            ds = r.datasets.get(p)
            if ds is None:
                r.fail(p, "must be a dataset")
            if ds.ndim not in (2, 3):
                r.fail(p, f"has shape {ds.shape}, expected (nq, npoints) or (nq, npoints, components)")
            r.expect(p, (nq, npoints, *ds.shape[2:]), "num")
            fields.append(k)

    groups = {g: {"datasets": {}, "attrs": {}} for g in SIDE_GROUPS if g in f}
    for gname, spec in groups.items():
        gg = r.group(gname)
        spec["attrs"] = {str(k): r.text(v, f"{gname}.{k}") for k, v in r.attrs_of(gg).items()}
        ns = None
        if gname == GROUP_SECTION_FORCES:  # planar: stations x (ns,); space frame: s (ns,) along each member
            axis = "s" if f"{GROUP_SECTION_FORCES}/member" in r.datasets else "x"
            if f"{GROUP_SECTION_FORCES}/{axis}" in r.datasets:
                r.expect(f"{GROUP_SECTION_FORCES}/{axis}", (None,), "num")
                ns = r.datasets[f"{GROUP_SECTION_FORCES}/{axis}"].shape[0]
        elif gname == GROUP_STRESS_POINTS:
            r.expect(f"{GROUP_STRESS_POINTS}/labels", (None,), "str")
            ns = r.datasets[f"{GROUP_STRESS_POINTS}/labels"].shape[0]
        for k in gg:
            p = f"{gname}/{k}"
            ds = r.datasets.get(p)
            if ds is None or (gname == GROUP_MODES and k in ("frequencies_hz", "kinds", "names")):
                continue  # a subgroup or a standard mode list: not part of the side group
            if gname == GROUP_MODES:
                r.expect(p, (nq,), "str" if p in STRING_DATASETS else "num")
            elif gname == GROUP_STIFFENING:
                if k in ("Cr", "Oe"):
                    r.expect(p, (nq, 3 if k == "Cr" else 6, nq), "num")
                elif k == "loads":
                    r.expect(p, (None,), "str")
                else:
                    continue
            elif gname == GROUP_INERTIA:
                if k == "A":
                    r.expect(p, (3, 3, nq, nq), "num")
                else:
                    continue
            elif gname == GROUP_STRESS_POINTS:  # labels (np,), xyz (np, 3), sigma (np, 6, nq)
                if k == "labels":
                    pass
                elif k in ("xyz", "sigma"):
                    r.expect(p, (ns, 3) if k == "xyz" else (ns, 6, nq), "num")
                else:
                    continue
            else:  # section_forces: (stations,) or (stations, nq); a space frame's member (ns,), xyz (ns, 3)
                if ns is None:
                    r.fail(f"{GROUP_SECTION_FORCES}/{axis}", "is missing")
                if k == "member":
                    r.expect(p, (ns,), "int")
                elif k == "xyz" and axis == "s":
                    r.expect(p, (ns, 3), "num")
                else:
                    r.expect(p, (ns,) if ds.ndim == 1 else (ns, nq), "num")
            spec["datasets"][k] = "str" if p in STRING_DATASETS else "num"
    return {"conventions": conventions, "mass": mass, "nq": nq, "nodes": nodes, "body": body, "extras": extras,
            "provenance": provenance, "npoints": npoints, "cells": cells, "fields": fields, "groups": groups}


def _build(r: _Reader, s: dict) -> SID:
    """Step 4: the SID from the values read (shapes and types checked in step 2)."""
    nq = s["nq"]
    names = r.text_list(r.values["refmod/ielastq"], "refmod/ielastq")
    refmod = Refmod(s["mass"], nq, names)
    frames = {}
    for label, spec in s["nodes"].items():
        objs = {k: r.taylor(v) for k, v in spec["objects"].items()}
        frames[label] = SIDNode(spec["label"], spec["rframe"], **objs)
    body = {name: r.taylor(spec) for name, spec in s["body"].items()}
    extras = {"frequencies_hz": None, "mode_kinds": None, "mode_names": None}
    if "frequencies_hz" in s["extras"]:
        extras["frequencies_hz"] = r.floats(f"{GROUP_MODES}/frequencies_hz")
    if "kinds" in s["extras"]:
        extras["mode_kinds"] = r.text_list(r.values[f"{GROUP_MODES}/kinds"], f"{GROUP_MODES}/kinds")
    if "names" in s["extras"]:
        extras["mode_names"] = r.text_list(r.values[f"{GROUP_MODES}/names"], f"{GROUP_MODES}/names")
    mesh = None
    if s["npoints"] is not None:
        cells = {}
        for k in s["cells"]:
            conn = np.asarray(r.values[f"{GROUP_MESH}/cells/{k}"])
            if conn.size and (conn.min() < 0 or conn.max() >= s["npoints"]):
                r.fail(f"{GROUP_MESH}/cells/{k}", f"refers to points outside 0..{s['npoints'] - 1}")
            cells[k] = conn
        mesh = {"points": r.floats(f"{GROUP_MESH}/points"), "cells": cells}
    fields = None
    if s["fields"]:
        fields = {k: r.floats(f"{GROUP_FIELDS}/{k}") for k in s["fields"]}
    groups = {}
    for gname, spec in s["groups"].items():
        data = {}
        for k, kind in spec["datasets"].items():
            p = f"{gname}/{k}"
            data[k] = r.text_list(r.values[p], p) if kind == "str" else np.asarray(r.values[p])
        data.update(spec["attrs"])
        if data:
            groups[gname] = data
    return SID(refmod=refmod, frames=frames, **body, conventions=s["conventions"], provenance=s["provenance"],
               mesh=mesh, fields=fields, groups=groups, **extras)


HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"  # the HDF5 signature at the start of every file this writer makes
register_format("hdf5", (".h5", ".hdf5"), reader=read_sid_hdf5, writer=write_sid_hdf5,
                checked_reader=read_sid_hdf5_checked, checksum="SHA-256 over all datasets and attributes",
                description="HDF5, every object of the SID and its side groups (docs/sid-hdf5.md)", magic=HDF5_MAGIC)
