"""Capture the golden SID content hashes: every shipped model x shipped mode set that reduces.

Run from the repository root: ``python tests/golden/capture.py`` writes tests/data/golden/sid_hashes.json.
Rerun it only when a change is meant to change the numbers, and say so in the commit.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as tests/conftest.py: BLAS threads change round-off

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from sid_content import fingerprint, sid_content_hash  # noqa: E402

from flexsid.errors import InputError  # noqa: E402
from flexsid.paths import data_dir  # noqa: E402
from preprocess.model_file import load_model  # noqa: E402
from reducer.reduce import reduce  # noqa: E402


def combinations():
    """(model name, mode-set name) of every shipped pair, sorted."""
    models = sorted(p.stem for p in (data_dir() / "models").glob("*.toml"))
    modesets = sorted(p.stem for p in (data_dir() / "modesets").glob("*.toml"))
    return [(m, s) for m in models for s in modesets]


def main() -> int:
    out, refused = {}, {}
    for m, s in combinations():
        model = load_model(data_dir() / "models" / f"{m}.toml")
        try:
            sid = reduce(model, data_dir() / "modesets" / f"{s}.toml")
        except (InputError, ValueError) as e:
            refused[f"{m} x {s}"] = str(e).splitlines()[0][:200]
            continue
        out[f"{m} x {s}"] = sid_content_hash(sid)
        print(m, s, out[f"{m} x {s}"][:16], flush=True)
    dest = HERE.parent / "data" / "golden" / "sid_hashes.json"
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(json.dumps({"hashes": out, "refused": refused, "fingerprint": fingerprint()}, indent=1,
                               sort_keys=True) + "\n")
    print(f"{len(out)} hashed, {len(refused)} refused -> {dest}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
