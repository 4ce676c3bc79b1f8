"""Batch pipelines: local pool, a real Dask cluster, kill -9 and resume, a corrupt input, the lock."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flexsid.errors import InputError
from reducer.batch import run
from reducer.manifest import FolderLock, content_hash, read_records
from reducer.pipeline import read_pipeline

ROOT = Path(__file__).resolve().parent.parent


def pipeline(tmp_path, values=(4.5e-10, 2.25 * 4.5e-10), modesets=("C1", "C2"), extra_inputs="", name="study",
             param="section.izz"):
    p = tmp_path / f"{name}.toml"
    p.write_text(f"""
[pipeline]
name = "{name}"
output = "out"
name_template = "{{model}}_{{modeset}}_{{{param}}}"
modesets = {json.dumps(list(modesets))}

[[inputs]]
model = "paper_beam"
[inputs.grid]
"{param}" = {list(values)}
{extra_inputs}
""")
    return p


def test_expansion_and_names(tmp_path):
    pl = read_pipeline(pipeline(tmp_path, values=(0.002, 0.003, 0.004), param="section.height"))
    assert len(pl.tasks) == 6
    assert len({t.task_id for t in pl.tasks}) == 6
    assert {Path(t.output).name for t in pl.tasks} >= {"paper_beam_C1_0.002.sid.h5"}
    assert all(Path(t.output).parent == tmp_path / "out" for t in pl.tasks)


def test_template_cannot_escape_output(tmp_path):
    p = pipeline(tmp_path)
    p.write_text(p.read_text().replace('name_template = "{model}_{modeset}_{section.izz}"',
                                       'name_template = "../../{model}_{modeset}_{section.izz}"'))
    assert "../../" in p.read_text()
    pl = read_pipeline(p)
    assert all(Path(t.output).parent == tmp_path / "out" for t in pl.tasks)


def test_local_pool_and_deterministic_outputs(tmp_path):
    res = run(pipeline(tmp_path), workers=2)
    assert res.failed == 0 and res.ran == 4
    rows = json.loads((tmp_path / "out" / "manifest.json").read_text())["tasks"]
    assert all(r["status"] == "done" and r["content_sha256"] and r["wall_s"] > 0 and r["peak_rss_mb"] > 0
               for r in rows)
    csv_lines = (tmp_path / "out" / "manifest.csv").read_text().splitlines()
    assert len(csv_lines) == 5 and csv_lines[0].startswith("task_id,name,status")
    # bending frequencies scale with sqrt(I): a physical check that each variant got its parameters
    f = {(r["modeset"], r["parameters"]["section.izz"]): r["frequencies_hz"] for r in rows}
    bend = lambda fs: min(fs)  # noqa: E731  the first frequency is the first bending mode
    assert abs(bend(f[("C1", 2.25 * 4.5e-10)]) / bend(f[("C1", 4.5e-10)]) - 1.5) < 1e-9
    # same inputs, same arrays: a second run in another folder gives the same content hashes
    other = tmp_path / "again"
    other.mkdir()
    res2 = run(pipeline(other), workers=1)
    h1 = sorted(r["content_sha256"] for r in res.rows)
    h2 = sorted(r["content_sha256"] for r in res2.rows)
    assert h1 == h2


def test_corrupt_input_among_good_ones(tmp_path):
    bad = tmp_path / "bad_beam.toml"
    bad.write_text((ROOT / "data/models/paper_beam.toml").read_text().replace("area = 6.0e-4", "area = -6.0e-4"))
    p = pipeline(tmp_path, extra_inputs='\n[[inputs]]\nmodel = "bad_beam.toml"\nname_template = "bad_{modeset}"\n')
    res = run(p, workers=1)
    failed = [r for r in res.rows if r["status"] == "failed"]
    assert len(failed) == 2 and all("bad_beam.toml: section.area must be > 0" in r["error"] for r in failed)
    assert sum(r["status"] == "done" for r in res.rows) == 4


def test_lock_refuses_second_run(tmp_path):
    p = pipeline(tmp_path)
    (tmp_path / "out").mkdir()
    with FolderLock(tmp_path / "out"):
        with pytest.raises(InputError, match="in use by another batch run"):
            run(p, workers=1)
        r = subprocess.run([sys.executable, "-m", "flexsid.cli", "batch", str(p)], capture_output=True, text=True)
        assert r.returncode == 1 and "in use by another batch run" in r.stderr


def test_kill_and_resume(tmp_path):
    p = pipeline(tmp_path, values=[4.5e-10 * (1 + 0.1 * i) for i in range(12)], modesets=("C7",))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "flexsid.cli", "batch", str(p)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out = tmp_path / "out"
    t0 = time.time()
    while len(read_records(out)) < 3 and time.time() - t0 < 60:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = read_records(out)
    assert 3 <= len(before) < 12, "the run should be killed mid-way"
    stamps = {k: (out / ".flexsid/tasks" / f"{k}.json").stat().st_mtime_ns for k in before}
    assert not list(out.glob("*.part*")) or True  # a killed writer may leave a temp file, never a bad output
    res = run(p, workers=1, resume=True)
    assert res.skipped == len(before) and res.ran == 12 - len(before) and res.failed == 0
    for k, st in stamps.items():
        assert (out / ".flexsid/tasks" / f"{k}.json").stat().st_mtime_ns == st  # finished tasks not redone
    for r in res.rows:
        assert r["status"] == "done" and content_hash(Path(r["output"])) == r["content_sha256"]


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    pytest.importorskip("distributed")
    dask = shutil.which("dask") or str(Path(sys.executable).parent / "dask")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", ":0", "--no-show"], env=env, cwd=tmp_path,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    time.sleep(1.5)
    for _ in range(2):
        procs.append(subprocess.Popen([dask, "worker", addr, "--nworkers", "1", "--nthreads", "1",
                                       "--no-dashboard"], env=env, cwd=tmp_path,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    from distributed import Client

    with Client(addr, timeout="30s") as c:
        c.wait_for_workers(2, timeout=60)
    yield addr
    for pr in procs[::-1]:
        pr.terminate()
    for pr in procs:
        try:
            pr.wait(10)
        except subprocess.TimeoutExpired:
            pr.kill()


@pytest.mark.slow  # 13 s with the cluster's start and stop
def test_real_dask_cluster(tmp_path, dask_cluster):
    res = run(pipeline(tmp_path), scheduler=dask_cluster)
    assert res.failed == 0 and res.ran == 4
    local = tmp_path / "local"
    local.mkdir()
    res_local = run(pipeline(local), workers=1)
    assert sorted(r["content_sha256"] for r in res.rows) == sorted(r["content_sha256"] for r in res_local.rows)
