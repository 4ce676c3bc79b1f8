"""Batch scaling: 100 reductions of paper-beam variants with 1 and 2 workers (process pool), and the
per-task overhead of the Dask path (LocalCluster) against the local pool.

Prints one JSON line per configuration and a summary line with the speed-up (goal >= 1.8 on 2
cores) and the overhead per task. Usage: python benchmarks/batch_scaling.py [--tasks 100] [--modeset C7]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def make_pipeline(folder: Path, n: int, modeset: str) -> Path:
    heights = [0.002 + 0.002 * i / max(n - 1, 1) for i in range(n)]
    p = folder / "bench.toml"
    p.write_text(f"""
[pipeline]
name = "bench"
output = "out"
name_template = "{{model}}_{{modeset}}_{{section.height}}"
modesets = ["{modeset}"]

[[inputs]]
model = "paper_beam"
[inputs.zip]
"section.height" = {heights}
""")
    return p


def timed(n, modeset, **kw):
    from reducer.batch import run

    with tempfile.TemporaryDirectory() as d:
        p = make_pipeline(Path(d), n, modeset)
        t0 = time.perf_counter()
        res = run(p, progress=False, **kw)
        wall = time.perf_counter() - t0
        assert res.failed == 0, [r["error"] for r in res.rows if r["status"] == "failed"][:3]
        task_s = sum(r["wall_s"] for r in res.rows)
    return wall, task_s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tasks", type=int, default=100)
    ap.add_argument("--modeset", default="C7")
    a = ap.parse_args()
    # warm up this process (imports, first reduction) so that 1 worker in-process and the pool's
    # workers (preloaded by their forkserver) start alike; the workers' own start stays in their time
    with tempfile.TemporaryDirectory() as d:
        from reducer.batch import run

        run(make_pipeline(Path(d), 1, a.modeset), progress=False)
    results = {}
    for label, kw in [("pool_1", dict(workers=1, engine="pool")), ("pool_2", dict(workers=2, engine="pool")),
                      ("dask_2", dict(workers=2, engine="dask"))]:
        wall, task_s = timed(a.tasks, a.modeset, **kw)
        results[label] = wall
        print(json.dumps({"bench": "batch_scaling", "config": label, "tasks": a.tasks, "modeset": a.modeset,
                          "wall_s": round(wall, 3), "sum_task_s": round(task_s, 3),
                          "per_task_ms": round(1e3 * wall / a.tasks, 2)}), flush=True)
    print(json.dumps({"bench": "batch_scaling", "summary": True, "tasks": a.tasks,
                      "speedup_2_workers": round(results["pool_1"] / results["pool_2"], 3),
                      "dask_overhead_per_task_ms": round(1e3 * (results["dask_2"] - results["pool_2"]) / a.tasks, 2),
                      "cores": os.cpu_count()}), flush=True)


if __name__ == "__main__":
    main()
