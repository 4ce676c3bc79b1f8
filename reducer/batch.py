"""Batch reduction pipelines: the same tasks on a local process pool, a Dask LocalCluster, or a
running Dask scheduler (``scheduler="tcp://host:8786"``).

``run(pipeline)`` locks the output folder, skips tasks whose record and output are valid (with
``resume=True``), runs the rest, writes each record as its task finishes, and rebuilds the
manifest. Ctrl-C cancels what has not started, keeps every finished task and exits cleanly.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from flexsid.errors import InputError, UsageError

from .manifest import FolderLock, is_finished, read_records, write_manifest, write_record
from .pipeline import Pipeline, read_pipeline

ENGINES = ("pool", "dask")


@dataclass
class BatchResult:
    pipeline: Pipeline
    rows: list[dict]
    ran: int
    skipped: int
    failed: int
    wall_s: float
    interrupted: bool = False

    @property
    def manifest(self) -> Path:
        return self.pipeline.output_dir / "manifest.json"


def plan(pipeline: Pipeline, resume: bool) -> tuple[list, list]:
    """(tasks to run, tasks already finished). Without resume an existing finished output is redone."""
    records = read_records(pipeline.output_dir) if resume else {}
    todo, done = [], []
    for t in pipeline.tasks:
        (done if resume and is_finished(records.get(t.task_id)) else todo).append(t)
    return todo, done


def _progress(total: int, enabled: bool):
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="task", disable=not enabled, dynamic_ncols=True,
                bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_fmt}] {postfix}")


def run(pipeline: str | Path | Pipeline, workers: int = 1, scheduler: str | None = None, resume: bool = False,
        dry_run: bool = False, engine: str = "pool", progress: bool | None = None,
        output: str | Path | None = None) -> BatchResult:
    """Run a pipeline. ``engine``: "pool" (concurrent.futures processes) or "dask" (LocalCluster);
    ``scheduler`` (a Dask address) overrides both and runs on that cluster; ``output`` replaces
    the pipeline's output folder."""
    pl = pipeline if isinstance(pipeline, Pipeline) else read_pipeline(pipeline, output)
    if workers < 1:
        raise UsageError(f"--workers must be >= 1, got {workers}")
    if engine not in ENGINES:
        raise UsageError(f"engine must be one of {ENGINES}, got {engine!r}")
    if progress is None:
        progress = sys.stderr.isatty()
    t0 = time.perf_counter()
    if dry_run:
        todo, done = plan(pl, resume) if pl.output_dir.exists() else (pl.tasks, [])
        rows = [{"task_id": t.task_id, "name": t.name, "status": "would run" if t in todo else "done",
                 "output": t.output, "parameters": t.overrides} for t in pl.tasks]
        return BatchResult(pl, rows, 0, len(done), 0, time.perf_counter() - t0)

    pl.output_dir.mkdir(parents=True, exist_ok=True)
    with FolderLock(pl.output_dir):
        todo, done = plan(pl, resume)
        bar = _progress(len(todo), progress)
        failed = 0
        interrupted = False

        def finished(rec):
            nonlocal failed
            write_record(pl.output_dir, rec)
            failed += rec["status"] != "done"
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"failed {failed}" if failed else "")

        payloads = [t.to_dict() for t in todo]
        try:
            if scheduler or engine == "dask":
                _run_dask(payloads, workers, scheduler, finished)
            elif workers == 1:
                from .batch_task import run_task

                for p in payloads:
                    finished(run_task(p))
            else:
                _run_pool(payloads, workers, finished)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if bar is not None:
                bar.close()
            rows = write_manifest(pl.output_dir, pl.name, pl.tasks, read_records(pl.output_dir))
    return BatchResult(pl, rows, len(todo), len(done), failed, time.perf_counter() - t0, interrupted)


def _result(future, payload) -> dict:
    """The task's record, or a failed record if its worker died (the batch goes on)."""
    try:
        return future.result()
    except KeyboardInterrupt:
        raise
    except Exception as exc:
        return {"task_id": payload["task_id"], "name": payload["name"], "output": payload["output"],
                "status": "failed", "error": f"worker failed: {type(exc).__name__}: {exc}"}


def _run_pool(payloads, workers, finished):
    import concurrent.futures as cf
    import multiprocessing as mp

    from .batch_task import run_task

    # forkserver: workers fork from a clean server that imported the solver stack once, so they
    # start in milliseconds without inheriting this process's threads, BLAS or HDF5 state
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["reducer.batch_task", "preprocess.model_file", "reducer.reduce", "flexsid.sid",
                                "h5py", "scipy.sparse.linalg", "skfem"])
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futs = {ex.submit(run_task, p): p for p in payloads}
        try:
            for f in cf.as_completed(futs):
                finished(_result(f, futs[f]))
        except KeyboardInterrupt:
            for f in futs:
                f.cancel()
            ex.shutdown(wait=False, cancel_futures=True)
            raise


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
