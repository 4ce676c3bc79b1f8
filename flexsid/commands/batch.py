"""Run a batch reduction pipeline (TOML) on a local process pool, a Dask LocalCluster or a Dask scheduler.

``flexsid batch PIPELINE [--workers N] [-o/--output DIR] [--dry-run] [--resume]``. PIPELINE is a pipeline
file or the name of a shipped one (data/pipelines, e.g. ``paper_beam_study``); its models and mode sets
are files relative to it or shipped names. The SID files, one record per task and manifest.json/.csv go
to the output folder: ``-o/--output``, else the pipeline's ``[pipeline].output`` (relative to the pipeline
file; for a shipped pipeline relative to the current folder). Schema: docs/batch.md.
"""

from __future__ import annotations

import sys

from flexsid import console


def add_arguments(p):
    p.add_argument("pipeline", help="The pipeline file (TOML, see docs/batch.md) or the name of a shipped one "
                                    "(data/pipelines, e.g. paper_beam_study).")
    p.add_argument("--workers", type=int, default=1, help="Run this many local worker processes (default 1).")
    p.add_argument("--engine", choices=("pool", "dask"), default="pool",
                   help="Run the local workers as a process pool (default) or a Dask LocalCluster.")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Run on a running Dask scheduler instead, e.g. tcp://host:8786.")
    p.add_argument("--resume", action="store_true", help="Redo only the tasks without a valid finished output.")
    p.add_argument("--dry-run", action="store_true", help="List the tasks and compute nothing.")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="Write into this output folder (default: the pipeline's [pipeline].output; for a shipped "
                        "pipeline, relative to the current folder).")
    p.add_argument("--force", action="store_true",
                   help="Write into an output folder that holds another pipeline's manifest.")


def run(args) -> int:
    from reducer.batch import run as run_batch

    res = run_batch(args.pipeline, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                    dry_run=args.dry_run, engine=args.engine, output=args.output,
                    force=args.force)
    pl = res.pipeline
    if args.dry_run:
        for r in res.rows:
            print(f"{r['status']:>9}  {r['name']}  {r['parameters']}")
        print(f"{len(res.rows)} tasks, {sum(r['status'] == 'would run' for r in res.rows)} to run, "
              f"output folder {pl.output_dir} (parameters: model fields in SI units)")
        return 0
    done = sum(r["status"] == "done" for r in res.rows)
    print(f"{pl.name}: {len(pl.tasks)} tasks: {done} done, {res.failed} failed now, {res.skipped} already finished; "
          f"{res.wall_s:.1f} s wall; output folder {pl.output_dir}")
    for r in res.rows:
        if r["status"] == "failed":
            print(f"  failed {r['name']}: {r['error']}")
    if res.ran - res.failed > 0:
        console.wrote(pl.output_dir, f"{res.ran - res.failed} SID files and their records (folder)")
    if res.manifest_error:
        print(f"flexsid batch: error: {res.manifest_error}", file=sys.stderr)
    else:
        console.wrote(res.manifest, "manifest (JSON)")
        csv = res.manifest.with_suffix(".csv")
        if csv.is_file():
            console.wrote(csv, "manifest (CSV)")
    if res.interrupted:
        print("interrupted: finished tasks are kept; run again with --resume")
        return 130
    return 1 if res.manifest_error or any(r["status"] == "failed" for r in res.rows) else 0
