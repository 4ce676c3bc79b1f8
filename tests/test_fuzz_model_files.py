"""Fuzzing the model-file loader: any damaged file ends in a flexsid error with a message, never a traceback."""

import math
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexsid.errors import FlexsidError
from preprocess.model_file import load_model

SRC = Path(__file__).resolve().parent.parent / "data" / "models" / "paper_beam.toml"
TEXT = SRC.read_text()
DATA = tomllib.loads(TEXT)


def dump(d: dict) -> str:
    """A minimal TOML writer for tables of scalars, lists and inline tables (enough for models)."""

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            if isinstance(v, float) and not math.isfinite(v):
                return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
            return repr(v)
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(val(a) for a in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f'"{k}" = {val(a)}' for k, a in v.items()) + " }"
        raise TypeError(v)

    out = []
    for k, v in d.items():
        if not isinstance(v, dict):
            out.append(f'"{k}" = {val(v)}')
    for k, v in d.items():
        if isinstance(v, dict):
            out.append(f'\n["{k}"]')
            out.extend(f'"{a}" = {val(b)}' for a, b in v.items())
    return "\n".join(out) + "\n"


def test_dump_round_trip():
    assert tomllib.loads(dump(DATA)) == DATA


values = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8), st.lists(st.floats(-10, 10), max_size=3), st.just({}), st.just({"x": "a"}),
)
paths = [(t, k) for t, tab in DATA.items() for k in tab]


def mutated(draw_ops):
    d = {t: dict(v) for t, v in DATA.items()}
    for op, (t, k), v in draw_ops:
        if t not in d:
            continue
        if op == "delete":
            d[t].pop(k, None)
        elif op == "drop_table":
            d.pop(t)
        elif op == "unknown":
            d[t][k + "_x"] = 1
        elif v is not None:
            d[t][k] = v
    return d


ops = st.lists(st.tuples(st.sampled_from(["delete", "drop_table", "unknown", "set", "set"]),
                         st.sampled_from(paths), values), min_size=1, max_size=3)


@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ops)
def test_field_mutations_end_in_flexsid_errors(tmp_path, draw_ops):
    p = tmp_path / "fuzz.toml"
    p.write_text(dump(mutated(draw_ops)))
    try:
        load_model(p)
    except FlexsidError as exc:
        msg = str(exc)
        assert msg.startswith("fuzz.toml: ") and "\n" not in msg


@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, len(TEXT)), st.integers(0, 40), st.binary(max_size=4))
def test_text_damage_ends_in_flexsid_errors(tmp_path, cut, span, junk):
    p = tmp_path / "fuzz.toml"
    p.write_bytes(TEXT.encode()[:cut] + junk + TEXT.encode()[cut + span:])
    try:
        load_model(p)
    except FlexsidError as exc:
        assert str(exc).startswith("fuzz.toml: ")
