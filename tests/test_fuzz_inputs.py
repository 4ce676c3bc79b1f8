"""Fuzzing the mode-set, load-case, pipeline and system-file loaders (and their use): random line deletions and
value swaps of the shipped files. Every failure must be a flexsid error naming the file."""

import re
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexsid.errors import FlexsidError
from mbs.system_file import build_system, load_system_file
from reducer.basis import build_basis
from reducer.batch import run as run_pipeline
from reducer.compare import compare
from reducer.loadcase import read_loadcase
from reducer.modeset import load_modeset

ROOT = Path(__file__).resolve().parent.parent
VALUES = ["-1", "0", "1e-300", '"x"', '"3"', "true", "[1, 2]", "[]", "{}", "inf", "nan", "-inf", "99999999999",
          '"simply-supported"', '"bending"', '"*"', "[\"1\", \"3\"]"]
KV = re.compile(r"^(\s*[\"A-Za-z0-9_.]+\s*=\s*)(.+)$")


def mutate(text: str, ops) -> str:
    lines = text.splitlines()
    for kind, pos, val in ops:
        if not lines:
            break
        i = int(pos * (len(lines) - 1))
        if kind == "delete":
            del lines[i]
        else:
            m = KV.match(lines[i])
            if m:
                lines[i] = m.group(1) + val
    return "\n".join(lines) + "\n"


OPS = st.lists(st.tuples(st.sampled_from(["delete", "value", "value"]), st.floats(0, 1), st.sampled_from(VALUES)),
               min_size=1, max_size=3)
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])  # examples: conftest


def check(exc: FlexsidError, name: str):
    msg = str(exc)
    assert name in msg and "\n" not in msg, msg


@settings(**SETTINGS)
@given(OPS, st.sampled_from(["C7", "B8", "C4", "T7"]))
def test_modeset_files(tmp_path, paper_beam, ops, which):
    p = tmp_path / "fuzz_ms.toml"
    p.write_text(mutate((ROOT / f"data/modesets/{which}.toml").read_text(), ops))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            build_basis(paper_beam, load_modeset(p))
    except FlexsidError as exc:
        check(exc, "fuzz_ms.toml")


def _compare_paper_config2(paper_beam, path):
    compare(paper_beam, ["C1"], read_loadcase(path))


def _dry_run_pipeline(paper_beam, path):
    run_pipeline(path, dry_run=True, progress=False)


def _build_system_file(paper_beam, path):
    build_system(load_system_file(path, {}))


# (shipped file, what reads and uses it): each damaged copy must end in a flexsid error naming the copy
USERS = {
    "data/loadcases/paper_config2.toml": _compare_paper_config2,
    "data/pipelines/paper_beam_study.toml": _dry_run_pipeline,
    "data/systems/pendulum_rigid.toml": _build_system_file,
}


@pytest.mark.parametrize("shipped", sorted(USERS))
@settings(**SETTINGS)
@given(OPS)
def test_damaged_copies_of_shipped_files(tmp_path, paper_beam, shipped, ops):
    p = tmp_path / f"fuzz_{Path(shipped).stem}.toml"
    p.write_text(mutate((ROOT / shipped).read_text(), ops))
    try:
        USERS[shipped](paper_beam, p)
    except FlexsidError as exc:
        check(exc, p.name)
