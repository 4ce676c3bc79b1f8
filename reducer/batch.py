"""Batch reduction pipelines: the same tasks on a local process pool, a Dask LocalCluster, or a
running Dask scheduler (``scheduler="tcp://host:8786"``).

``run(pipeline)`` locks the output folder, refuses one that holds another pipeline's manifest
(unless ``force``), skips tasks whose record and output are valid (with ``resume=True``), runs the
rest, writes each record as its task finishes, and rebuilds the manifest. A dead worker fails
only its own task (retried once, see :mod:`reducer.workpool`). Ctrl-C stops what runs, keeps
every finished task and writes the manifest.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

from flexsid.errors import FlexsidError, InputError, UsageError

from .manifest import (FolderLock, is_finished, manifest_rows, read_manifest_owner, read_records, write_manifest,
                       write_record)
from .batch_task import run_task
from .pipeline import Pipeline, read_pipeline
from .workpool import run_pool

ENGINES = ("pool", "dask")
SCHEDULER_SCHEMES = ("tcp", "tls", "inproc", "ucx")


@dataclass
class BatchResult:
    pipeline: Pipeline
    rows: list[dict]
    ran: int
    skipped: int
    failed: int
    wall_s: float
    interrupted: bool = False
    manifest_error: str | None = None  # the manifest or some records could not be written

    @property
    def manifest(self) -> Path:
        return self.pipeline.output_dir / "manifest.json"


def plan(pipeline: Pipeline, resume: bool) -> tuple[list, list]:
    """(tasks to run, tasks already finished). Without resume an existing finished output is redone;
    with it, each finished output is re-read (content hash and SID reader) and a damaged one redone."""
    records = read_records(pipeline.output_dir) if resume else {}
    todo, done = [], []
    for t in pipeline.tasks:
        (done if resume and is_finished(records.get(t.task_id), t.output) else todo).append(t)
    return todo, done


def check_scheduler(address: str) -> str:
    """A Dask scheduler address (tcp://, tls://, inproc:// or ucx:// with a host), else UsageError."""
    try:
        u = urlsplit(str(address))
        ok = u.scheme in SCHEDULER_SCHEMES and bool(u.hostname)
        u.port  # noqa: B018  a bad port raises ValueError
    except ValueError:
        ok = False
    if not ok:
        raise UsageError(f"--scheduler must be a Dask address such as tcp://host:8786 "
                         f"({', '.join(s + '://' for s in SCHEDULER_SCHEMES)} with a host), got {address!r}")
    return str(address)


def check_owner(pipeline: Pipeline, force: bool) -> None:
    """Refuse an output folder that holds another pipeline's manifest (unless ``force``)."""
    owner = read_manifest_owner(pipeline.output_dir)
    if owner is None or force:
        return
    name, file = owner
    if name == pipeline.name and (file is None or file == pipeline.file):
        return
    what = "a manifest.json that is not a batch manifest" if name == "?" else \
        f"the manifest of another pipeline ({name!r}{f', {file}' if file else ''})"
    raise InputError(f"holds {what}; choose another output or add --force to write into it",
                     file=str(pipeline.output_dir), field="pipeline.output")


def _sweep(pipeline: Pipeline) -> None:
    """Remove temporary files of dead processes from the output folder (a killed task's)."""
    from flexsid import atomic

    sweep = getattr(atomic, "sweep_stale", None)
    if sweep is not None:
        try:
            sweep(pipeline.output_dir)
        except (OSError, FlexsidError):
            pass


def _progress(total: int, enabled: bool | None, name: str = ""):
    """The tasks' progress bar (flexsid.console.progress: on a terminal, not with -q; ``enabled`` forces)."""
    from flexsid.console import progress

    return progress(total=total, desc=name or None, unit="task", enabled=enabled,
                    bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_fmt}] {postfix}")


def run(pipeline: str | Path | Pipeline, workers: int = 1, scheduler: str | None = None, resume: bool = False,
        dry_run: bool = False, engine: str = "pool", progress: bool | None = None,
        output: str | Path | None = None, force: bool = False) -> BatchResult:
    """Run a pipeline: every task's SID file, its record, and the manifest in the output folder.

    Parameters
    ----------
    pipeline : str, Path or Pipeline
        The pipeline file (a path or the name of a shipped one) or a read pipeline.
    workers : int
        Worker processes (1: the tasks run in this process).
    scheduler : str, optional
        A Dask scheduler address (tcp://host:8786); overrides ``engine`` and runs on that cluster.
    resume : bool
        Skip tasks whose record and output file are valid.
    dry_run : bool
        Plan only: the rows say "would run" or "done", nothing is written.
    engine : str
        "pool" (local worker processes) or "dask" (a LocalCluster).
    progress : bool, optional
        Show a progress bar (default: on a terminal, see :func:`flexsid.console.progress_enabled`).
    output : str or Path, optional
        Replaces the pipeline's output folder.
    force : bool
        Write into a folder that holds another pipeline's manifest.
    """
    if workers < 1:
        raise UsageError(f"--workers must be >= 1, got {workers}")
    if engine not in ENGINES:
        raise UsageError(f"engine must be one of {ENGINES}, got {engine!r}")
    if scheduler:
        check_scheduler(scheduler)
    pl = pipeline if isinstance(pipeline, Pipeline) else read_pipeline(pipeline, output)
    t0 = time.perf_counter()
    if dry_run:
        todo, done = plan(pl, resume) if pl.output_dir.exists() else (pl.tasks, [])
        rows = [{"task_id": t.task_id, "name": t.name, "status": "would run" if t in todo else "done",
                 "output": t.output, "parameters": t.overrides} for t in pl.tasks]
        return BatchResult(pl, rows, 0, len(done), 0, time.perf_counter() - t0)

    try:
        pl.output_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = "it exists and is not a folder" if pl.output_dir.exists() else exc.strerror
        raise InputError(f"cannot create the output folder: {reason}", file=str(pl.output_dir),
                         field="pipeline.output") from None
    with FolderLock(pl.output_dir):
        check_owner(pl, force)
        if resume:
            _sweep(pl)
        todo, done = plan(pl, resume)
        bar = _progress(len(todo), progress, pl.name)
        failed = 0
        interrupted = False
        unsaved: dict[str, dict] = {}  # records that could not be written (full disk)

        got: set[str] = set()

        def finished(rec):
            nonlocal failed
            got.add(rec["task_id"])
            try:
                write_record(pl.output_dir, rec)
            except (OSError, FlexsidError):
                unsaved[rec["task_id"]] = rec
            failed += rec["status"] != "done"
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"failed {failed}" if failed else "")

        payloads = [t.to_dict() for t in todo]
        manifest_error = None
        try:
            if scheduler or engine == "dask":
                _run_dask(payloads, workers, scheduler, finished)
            elif workers == 1:
                for p in payloads:
                    finished(run_task(p))
            else:
                run_pool(payloads, workers, finished)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if bar is not None:
                bar.close()
            _sweep(pl)
            stale = {t.task_id for t in todo} - got  # not redone (interrupted): their old records do not count
            records = {k: r for k, r in {**read_records(pl.output_dir), **unsaved}.items() if k not in stale}
            try:
                rows = write_manifest(pl.output_dir, pl.name, pl.tasks, records, pl.file)
            except (OSError, FlexsidError) as exc:
                rows = manifest_rows(pl.tasks, records)
                reason = getattr(exc, "strerror", None) or str(exc)
                manifest_error = f"cannot write the manifest in {pl.output_dir}: {reason}"
            if unsaved:
                manifest_error = (manifest_error + "; " if manifest_error else "") + \
                    f"{len(unsaved)} task records could not be written (a --resume redoes them)"
    return BatchResult(pl, rows, len(todo), len(done), failed, time.perf_counter() - t0, interrupted,
                       manifest_error)


def _result(future, payload) -> dict:
    """The task's record, or a failed record if its worker died (the batch goes on)."""
    try:
        return future.result()
    except KeyboardInterrupt:
        raise
    except Exception as exc:
        return {"task_id": payload["task_id"], "name": payload["name"], "output": payload["output"],
                "status": "failed", "error": f"worker failed: {type(exc).__name__}: {exc}"}


def _run_dask(payloads, workers, scheduler, finished):
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise InputError("the Dask engine needs dask.distributed: pip install 'flexsid[distributed]'",
                         field="--scheduler") from None
    from .batch_task import run_task

    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {exc}", field="--scheduler") from None
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futs = client.map(run_task, payloads, pure=False)
        by_key = dict(zip([f.key for f in futs], payloads))
        try:
            for f in as_completed(futs):
                finished(_result(f, by_key[f.key]))
        except KeyboardInterrupt:
            client.cancel(futs)
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
