"""Fuzzing the mode-set, load-case and pipeline loaders (and their use): random line deletions and
value swaps of the shipped files. Every failure must be a flexsid error naming the file."""

import re
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexsid.errors import FlexsidError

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
    from reducer.basis import build_basis
    from reducer.modeset import load_modeset

    p = tmp_path / "fuzz_ms.toml"
    p.write_text(mutate((ROOT / f"data/modesets/{which}.toml").read_text(), ops))
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            build_basis(paper_beam, load_modeset(p))
    except FlexsidError as exc:
        check(exc, "fuzz_ms.toml")


@settings(**SETTINGS)
@given(OPS)
def test_loadcase_files(tmp_path, paper_beam, ops):
    from reducer.compare import compare
    from reducer.loadcase import read_loadcase

    p = tmp_path / "fuzz_lc.toml"
    p.write_text(mutate((ROOT / "data/loadcases/paper_config2.toml").read_text(), ops))
    try:
        compare(paper_beam, ["C1"], read_loadcase(p))
    except FlexsidError as exc:
        check(exc, "fuzz_lc.toml")


@settings(**SETTINGS)
@given(OPS)
def test_pipeline_files(tmp_path, ops):
    from reducer.batch import run

    p = tmp_path / "fuzz_pl.toml"
    p.write_text(mutate((ROOT / "data/pipelines/paper_beam_study.toml").read_text(), ops))
    try:
        run(p, dry_run=True, progress=False)
    except FlexsidError as exc:
        check(exc, "fuzz_pl.toml")


@settings(**SETTINGS)
@given(OPS)
def test_system_files(tmp_path, ops):
    from mbs.system_file import build_system, load_system_file

    p = tmp_path / "fuzz_sys.toml"
    p.write_text(mutate((ROOT / "data/systems/pendulum_rigid.toml").read_text(), ops))
    try:
        build_system(load_system_file(p, {}))
    except FlexsidError as exc:
        check(exc, "fuzz_sys.toml")
