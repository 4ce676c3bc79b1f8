"""Run a batch reduction pipeline (TOML) on a local process pool, a Dask LocalCluster or a Dask scheduler."""

from __future__ import annotations

import sys


def add_arguments(p):
    p.add_argument("pipeline", help="pipeline file (TOML), see docs/batch.md")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    p.add_argument("--engine", choices=("pool", "dask"), default="pool",
                   help="local engine: a process pool (default) or a Dask LocalCluster")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a running Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--resume", action="store_true", help="redo only tasks without a valid finished output")
    p.add_argument("--dry-run", action="store_true", help="list the tasks, compute nothing")
    p.add_argument("--output", metavar="DIR", help="output folder (default: the pipeline's [pipeline].output)")
    p.add_argument("--force", action="store_true",
                   help="write into an output folder that holds another pipeline's manifest")


def run(args) -> int:
    from reducer.batch import run as run_batch

    res = run_batch(args.pipeline, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                    dry_run=args.dry_run, engine=args.engine, output=args.output,
                    force=args.force)
    pl = res.pipeline
    if args.dry_run:
        for r in res.rows:
            print(f"{r['status']:>9}  {r['name']}  {r['parameters']}")
        print(f"{len(res.rows)} tasks, {sum(r['status'] == 'would run' for r in res.rows)} to run, output {pl.output_dir}")
        return 0
    done = sum(r["status"] == "done" for r in res.rows)
    print(f"{pl.name}: {len(pl.tasks)} tasks: {done} done, {res.failed} failed now, {res.skipped} already finished; "
          f"{res.wall_s:.1f} s; manifest {'not written' if res.manifest_error else res.manifest}")
    for r in res.rows:
        if r["status"] == "failed":
            print(f"  failed {r['name']}: {r['error']}")
    if res.manifest_error:
        print(f"flexsid batch: error: {res.manifest_error}", file=sys.stderr)
    if res.interrupted:
        print("interrupted: finished tasks are kept; run again with --resume")
        return 130
    return 1 if res.manifest_error or any(r["status"] == "failed" for r in res.rows) else 0
