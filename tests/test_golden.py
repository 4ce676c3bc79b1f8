"""Golden test: a restructuring leaves every number as it was.

The reference values were captured from the code before the restructuring of issue 15 (commit
52d400c): ``tests/golden/capture.py`` for the SID content hashes of every shipped model x shipped
mode set (67 pairs that reduce, 13 that are refused with the same first line), and
``flexsid paper example1|example2 --all --no-figures --json`` for every entry of the paper's tables.
The hashes must be identical (bit for bit); the paper numbers agree to 1e-12 relative (the dynamic
routes run adaptive integrators whose step sequence is deterministic, so they too are identical
unless the arithmetic order changed).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from flexsid.errors import InputError
from flexsid.paths import data_dir
from preprocess.model_file import load_model
from reducer.reduce import reduce

GOLDEN = Path(__file__).parent / "data" / "golden"
sys.path.insert(0, str(Path(__file__).parent / "golden"))
from sid_content import fingerprint, sid_content_hash  # noqa: E402

# one pair per shipped model (and per frame type), cheap enough for the default suite (< 3 s together)
FAST_PAIRS = ["paper_beam x C7", "paper_beam x T2", "rect_beam x B8", "paper_beam_2d x C7",
              "stocky_beam_2d x B2", "l_bracket x tangent_n_plus_interface"]


def _golden_hashes() -> dict:
    return json.loads((GOLDEN / "sid_hashes.json").read_text())


def _where(gold: dict) -> str:
    """The capture's numpy/scipy/BLAS beside this run's: a hash moves with them, not only with the code."""
    now = fingerprint()
    if now == gold["fingerprint"]:
        return "same numpy, scipy, BLAS and threads as the capture: the code changed the numbers"
    return f"captured with {gold['fingerprint']}, running with {now}: recapture with tests/golden/capture.py"


def _hash_of(pair: str) -> str:
    m, s = pair.split(" x ")
    sid = reduce(load_model(data_dir() / "models" / f"{m}.toml"), data_dir() / "modesets" / f"{s}.toml")
    return sid_content_hash(sid)


@pytest.mark.parametrize("pair", FAST_PAIRS)
def test_sid_hashes_of_one_pair_per_model(pair):
    gold = _golden_hashes()
    assert _hash_of(pair) == gold["hashes"][pair], _where(gold)


@pytest.mark.slow
def test_sid_hashes_of_every_shipped_pair():
    gold = _golden_hashes()
    changed = [p for p, h in gold["hashes"].items() if _hash_of(p) != h]
    assert not changed, f"SID content changed for {changed}; {_where(gold)}"
    for pair, first_line in gold["refused"].items():
        m, s = pair.split(" x ")
        with pytest.raises((InputError, ValueError)) as e:
            reduce(load_model(data_dir() / "models" / f"{m}.toml"), data_dir() / "modesets" / f"{s}.toml")
        assert str(e.value).splitlines()[0][:200] == first_line


def _leaves(obj, path=()):
    """(path, value) of every number and string in a JSON document."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, path + (str(k),))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, path + (str(i),))
    else:
        yield path, obj


def _same_numbers(new, old, rtol: float = 1e-12) -> list[str]:
    """Entries whose value moved by more than rtol: relative to the value, or where that is near zero
    to 1e-3 of the largest value beside it (same parent; a value that is 0 in the paper's table)."""
    a, b = dict(_leaves(new)), dict(_leaves(old))
    if set(a) != set(b):
        return [f"entries differ: {sorted(set(a) ^ set(b))[:5]}"]
    scale: dict = {}
    for path, v in b.items():
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            scale[path[:-1]] = max(scale.get(path[:-1], 0.0), abs(v))
    bad = []
    for path, v in b.items():
        w = a[path]
        if isinstance(v, (int, float)) and not isinstance(v, bool) and isinstance(w, (int, float)):
            if abs(w - v) > rtol * max(abs(v), 1e-3 * scale[path[:-1]]):
                bad.append(f"{'/'.join(path)}: {w!r} != {v!r}")
        elif w != v:
            bad.append(f"{'/'.join(path)}: {w!r} != {v!r}")
    return bad


@pytest.mark.slow
@pytest.mark.parametrize("example", ["example1", "example2"])
def test_paper_all_gives_the_same_numbers(example, tmp_path):
    out = tmp_path / f"{example}.json"
    r = subprocess.run([sys.executable, "-m", "flexsid.cli", "paper", example, "--all", "--no-figures", "-q",
                        "-o", str(tmp_path), "--json", str(out)], capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr[-2000:]
    bad = _same_numbers(json.loads(out.read_text()), json.loads((GOLDEN / f"{example}_all.json").read_text()))
    assert not bad, "\n".join(bad[:20])
