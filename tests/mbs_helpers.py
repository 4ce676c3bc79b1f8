"""Helpers of the mbs tests (no tests here; its fixtures are files in tests/data): SID files made by the reducer, system files in TOML.

SID files are made once per test session with ``reducer.reduce.reduce_to_file`` (tests may use
the reducer; ``mbs`` itself reads only the SID file) and cached in a temporary folder.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

_DIR = Path(tempfile.mkdtemp(prefix="flexsid_mbs_tests_"))
atexit.register(shutil.rmtree, _DIR, True)
_CACHE: dict = {}
DATA = Path(__file__).resolve().parent / "data"


def fixture_text(name: str) -> str:
    """The text of the fixture file ``tests/data/<name>``."""
    return (DATA / name).read_text(encoding="utf-8")


KANE_MODEL = fixture_text("kane_beam.toml")

KANE_MODESET = fixture_text("modeset_kane.toml")


def tmp_dir() -> Path:
    return _DIR


def sid_file(modeset: str, model: str = "paper_beam", overrides: dict | None = None) -> Path:
    """A SID file of ``model`` reduced with ``modeset`` (names in data/modesets or TOML text)."""
    key = (model, modeset, tuple(sorted((overrides or {}).items())))
    if key in _CACHE:
        return _CACHE[key]
    from preprocess.model_file import load_model
    from reducer.reduce import reduce_to_file

    n = len(_CACHE)
    mpath = model
    if "\n" in model:
        mpath = _DIR / f"model_{n}.toml"
        mpath.write_text(model)
    mset = modeset
    if "\n" in modeset:
        mset = _DIR / f"modeset_{n}.toml"
        mset.write_text(modeset)
    out = _DIR / f"body_{n}.sid.h5"
    reduce_to_file(load_model(str(mpath), overrides or None), mset, out)
    _CACHE[key] = out
    return out


def write_system(text: str, name: str = "system") -> Path:
    """A system file in the temporary folder."""
    p = _DIR / f"{name}_{len(list(_DIR.glob(name + '_*.toml')))}.toml"
    p.write_text(text)
    return p


def run_file(path, overrides: dict | None = None, analysis: str | None = None, stiffening: bool | None = None,
             time_series: bool = True) -> dict:
    """Run a system file's analyses: name -> its record with the final state, as ``flexsid run``
    writes them (``mbs.run_result.RunResult.records``)."""
    from mbs.runner import run_analyses
    from mbs.system_file import load_system_file

    doc = load_system_file(path, overrides or {}, stiffening=stiffening)
    return run_analyses(doc, analysis, progress=False, time_series=time_series).records()


def crossing_times(t, y, level: float = 0.0):
    """Times where y crosses ``level`` upwards (linear interpolation)."""
    import numpy as np

    t = np.asarray(t)
    y = np.asarray(y) - level
    k = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
