"""Batch pipeline files (TOML): inputs x parameter variants x mode sets -> a list of reduction tasks.

Details: docs/batch.md, section "The module `reducer/pipeline.py`".
"""

from __future__ import annotations

import glob
import hashlib
import itertools
import json
import math
import os
import re
import stat
from dataclasses import asdict, dataclass, field
from pathlib import Path

from flexsid.errors import InputError
from flexsid.limits import check_count
from flexsid.paths import is_shipped, resolve_data_file, resolve_near
from flexsid.schema import Table, load_toml


@dataclass
class Task:
    """One reduction: a model (file + overrides) with a mode set, written to ``output``."""

    task_id: str
    name: str
    model: str  # model file path
    overrides: dict
    modeset: str  # mode-set file path
    output: str  # absolute path of the SID file
    mesh: str | None = None
    collect: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Pipeline:
    file: str
    name: str
    output_dir: Path
    tasks: list[Task]


_SAFE = re.compile(r"[^A-Za-z0-9._-]+")


def safe_name(text: str) -> str:
    """A file name from a template result: only letters, digits, '.', '_' and '-'; never '..'."""
    s = _SAFE.sub("_", text).strip("._") or "task"
    return s.replace("..", "_")[:150]


def _resolve(name: str, base: Path, subdir: str) -> Path:
    """A file relative to the pipeline's folder if it exists there, else a shipped data name
    (data/<subdir>/<name>.toml), else the name relative to the current folder."""
    return resolve_near(name, base, subdir) or resolve_data_file(name, subdir)


def pipeline_file(name_or_path: str | Path) -> Path:
    """A pipeline file as given, else the shipped one of that name (data/pipelines/<name>.toml)."""
    return resolve_data_file(str(name_or_path), "pipelines")


def _file_digest(path: Path) -> str:
    """SHA-256 of a regular file, read in blocks (never a FIFO or device: they would block or not end)."""
    h = hashlib.sha256()
    try:
        with os.fdopen(os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC), "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise InputError("is not a regular file", file=str(path))
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}", file=str(path)) from None
    return h.hexdigest()


def task_id(model_text_hash: str, overrides: dict, modeset_hash: str, mesh_hash: str = "", name: str = "") -> str:
    """The task's identity: the content of every file it reads, its overrides and its output name."""
    key = json.dumps([model_text_hash, sorted(overrides.items()), modeset_hash, mesh_hash, name], default=str)
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def _lists(t: Table | None) -> tuple[list[str], list[list]]:
    if t is None:
        return [], []
    keys = list(t.keys())
    lists = [t.raw(k) for k in keys]
    for k, v in zip(keys, lists):
        if not isinstance(v, list) or not v:
            raise t.error(k, f"must be a non-empty list of values, got {v!r}")
    return keys, lists


def _count_variants(inp: Table) -> int:
    """How many variants an input's grid and zip make (computed, not built)."""
    _, glists = _lists(inp.table("grid", required=False))
    zipped = inp.table("zip", required=False)
    _, zlists = _lists(zipped)
    n = {len(v) for v in zlists}
    if len(n) > 1:
        raise zipped.error(None, f"lists must have equal length, got {sorted(n)}")
    return math.prod(len(v) for v in glists) * (n.pop() if n else 1)


def _variants(inp: Table) -> list[dict]:
    gkeys, glists = _lists(inp.table("grid", required=False))
    zkeys, zlists = _lists(inp.table("zip", required=False))
    combos = [dict(zip(gkeys, c)) for c in itertools.product(*glists)]
    if zkeys:
        rows = [dict(zip(zkeys, r)) for r in zip(*zlists)]
        combos = [{**c, **r} for c in combos for r in rows]
    return combos


def _model_mesh(raw: dict | None, model_file: Path, overrides: dict) -> Path | None:
    """The mesh file a model names ([mesh].file, after the overrides), resolved as the model does."""
    f = overrides.get("mesh.file")
    if f is None:
        mesh = (raw or {}).get("mesh")
        f = mesh.get("file") if isinstance(mesh, dict) else None
    if not isinstance(f, str) or not f:
        return None
    path = Path(f)
    return path if path.is_absolute() else model_file.parent / path


def _raw_model(model_file: Path) -> dict | None:
    try:
        return load_toml(model_file, "model file")
    except InputError:
        return None  # the task reports it


def _fill(template: str, values: dict, file: str) -> str:
    """Replace each {name} (dotted names allowed) by the value of that parameter."""

    def sub(m):
        key = m.group(1)
        if key not in values:
            raise InputError(f"uses {{{key}}}, which is not a parameter; known: {', '.join(sorted(values))}",
                             file=file, field="pipeline.name_template")
        return str(values[key])

    return re.sub(r"\{([^{}]+)\}", sub, template)


def read_pipeline(path: str | Path, output: str | Path | None = None) -> Pipeline:
    """Parse and expand a pipeline file (or the name of a shipped one) into tasks (nothing is computed);
    ``output`` replaces the file's output folder. A shipped pipeline's own output folder is taken relative
    to the current folder: nothing is written into the installed data or the source tree."""
    p = pipeline_file(path)
    raw = load_toml(p, "pipeline file")
    file = str(p)
    top = Table(raw, file)
    pt = top.table("pipeline")
    name = pt.string("name", p.stem)
    out_rel = pt.string("output", f"{p.stem}_out")
    template = pt.string("name_template", "{model}_{modeset}")
    ms_raw = pt.raw("modesets")
    pt.finish()
    if output is not None:
        out_dir = Path(output).resolve()
    else:
        out_dir = ((Path.cwd() if is_shipped(p) else p.parent) / out_rel).resolve()

    if not isinstance(ms_raw, list) or not ms_raw or not all(isinstance(m, str) for m in ms_raw):
        raise pt.error("modesets", f"must be a non-empty list of mode-set names or files, got {ms_raw!r}")
    check_count(len(ms_raw), "tasks", file=file, field="pipeline.modesets")  # each one is a task at least
    modesets = []
    for m in ms_raw:
        f = _resolve(m, p.parent, "modesets")
        if not f.exists():
            raise InputError(f"names mode set {m!r}, found neither a file nor data/modesets/{m}.toml",
                             file=file, field="pipeline.modesets")
        modesets.append((Path(m).stem, f.resolve(), _file_digest(f)))

    collect_t = top.table("collect", required=False)
    collect = {"frequencies": True, "sid_summary": True}
    if collect_t is not None:
        collect = {k: collect_t.boolean(k, True) for k in ("frequencies", "sid_summary")}
        collect_t.finish()

    inputs_raw = top.raw("inputs")
    if not isinstance(inputs_raw, list) or not inputs_raw:
        raise top.error("inputs", "must be a non-empty array of tables ([[inputs]])")
    inputs = []
    total = 0
    for i, item in enumerate(inputs_raw):
        inp = Table(item, file, f"inputs[{i}]")
        model = inp.string("model", None)
        mesh_glob = inp.string("mesh", None)
        template_model = inp.string("template", None)
        name_tpl = inp.string("name_template", template)
        nvar = _count_variants(inp)
        inp.finish()
        if (model is None) == (mesh_glob is None):
            raise inp.error(None, "needs exactly one of model (a model file) or mesh (a glob of meshes)")
        if mesh_glob is not None:
            if template_model is None:
                raise inp.error("template", "is required with mesh (a model file whose [mesh].file is replaced)")
            mfile = (p.parent / template_model).resolve()
            meshes = sorted(glob.glob(str(p.parent / mesh_glob)))
            if not meshes:
                raise inp.error("mesh", f"matches no file: {mesh_glob}")
            sources = [(Path(m).stem, mfile, {"mesh.file": str(Path(m).resolve())}, m) for m in meshes]
        else:
            mfile = _resolve(model, p.parent, "models")
            if not mfile.exists():
                raise inp.error("model", f"names {model!r}, found neither a file nor data/models/{model}.toml")
            sources = [(Path(model).stem, mfile.resolve(), {}, None)]
        total += len(sources) * nvar * len(modesets)
        check_count(total, "tasks", file=file, field="inputs")  # before a single task is built
        inputs.append((inp, name_tpl, sources))

    tasks: list[Task] = []
    seen: dict[str, str] = {}
    ids: set[str] = set()
    digests: dict[Path, str] = {}

    def digest(path: Path) -> str:
        path = Path(path)
        if path not in digests:
            digests[path] = "missing" if not path.exists() else _file_digest(path)
        return digests[path]

    for inp, name_tpl, sources in inputs:
        variants = _variants(inp)
        for label, mf, base_over, mesh in sources:
            mhash = digest(mf)
            raw_model = _raw_model(mf)
            for over in variants:
                overrides = {**base_over, **over}
                mesh_file = _model_mesh(raw_model, mf, overrides)  # the mesh this variant reads, if any
                try:
                    meshhash = digest(mesh_file) if mesh_file is not None else ""
                except InputError:  # a FIFO or unreadable mesh: that task fails with the mesh reader's message
                    meshhash = "unreadable"
                mesh_col = mesh or (str(mesh_file) if mesh_file is not None else None)
                for ms_name, ms_file, ms_hash in modesets:
                    values = {"model": label, "modeset": ms_name, **over}
                    nm = safe_name(_fill(name_tpl, values, file))
                    tid = task_id(mhash, overrides, ms_hash, meshhash, nm)
                    if nm in seen and seen[nm] != tid:
                        raise InputError(f"gives the same output name {nm!r} to two different tasks; "
                                         "add the varied parameters to it", file=file, field="pipeline.name_template")
                    seen[nm] = tid
                    if tid in ids:  # the same task twice: run once, listed once
                        continue
                    ids.add(tid)
                    out = (out_dir / (nm + ".sid.h5")).resolve()
                    if out_dir not in out.parents:
                        raise InputError(f"output {out} would leave the output folder", file=file,
                                         field="pipeline.name_template")
                    tasks.append(Task(tid, nm, str(mf), overrides, str(ms_file), str(out), mesh_col, collect))
    top.finish()
    return Pipeline(str(p.resolve()), name, out_dir, tasks)
