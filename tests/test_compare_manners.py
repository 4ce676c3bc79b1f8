"""`flexsid compare` as its user reads it: the load case's equilibrium (a warning with the resultant
when it is not self-equilibrated), the reference row's label, eigenmodes apart from static modes
in the frequency summary, the options and the 'wrote' lines, and the figure (a legend per row,
outside the data; round-off drawn flat)."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest

from flexsid.cli import main
from preprocess.model_file import load_model
from reducer.compare import REFERENCE_LABEL, compare
from reducer.compare_plots import figure_internal_forces, flat_limits
from reducer.loadcase import read_loadcase

ONE_FORCE = """
[loadcase]
name = "one force"

[[node_force]]
node = "3"
fy = -10.0
"""

AXIAL = """
[loadcase]
name = "axial pull"

[[node_force]]
node = "1"
fx = -100.0

[[node_force]]
node = "3"
fx = 100.0
"""


@pytest.fixture(scope="module")
def beam():
    return load_model("paper_beam")


@pytest.fixture
def write(tmp_path):
    def w(name, text):
        p = tmp_path / name
        p.write_text(text)
        return p
    return w


def test_unbalanced_load_on_the_free_body_warns_with_its_resultant(beam, write, caplog):
    lc = read_loadcase(write("one.toml", ONE_FORCE))
    with caplog.at_level(logging.WARNING, logger="reducer.compare"):
        comp = compare(beam, ["B2"], lc)  # Buckens: the free body, inertia relief
    warn = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warn) == 1 and "\n" not in warn[0]
    # 10 N down at x = 2 m: resultant (0, -10) N and mz = -20 N m about node 1 at the origin
    assert warn[0].startswith("load case 'one force' is not self-equilibrated on the free body: resultant "
                              "(fx, fy) = (0, -10) N, mz = -20 N m about node '1' at (0, 0) m (model axes")
    eq = comp.equilibrium
    assert not eq["balanced"] and eq["force_n"] == pytest.approx([0.0, -10.0], abs=1e-9)
    assert eq["moment_nm"] == pytest.approx(-20.0, abs=1e-9) and eq["about_node"] == "1"


def test_balanced_load_case_does_not_warn(beam, caplog):
    with caplog.at_level(logging.WARNING, logger="reducer.compare"):
        comp = compare(beam, ["C2"], read_loadcase("paper_config2"))
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert comp.equilibrium["balanced"] and abs(comp.equilibrium["moment_nm"]) < 1e-9


def test_cli_warning_line_resultant_and_reference_label(write, tmp_path, capsys):
    out_json = tmp_path / "cmp.json"
    rc = main(["compare", "paper_beam", "--modesets", "B2,C7", "--load", str(write("one.toml", ONE_FORCE)),
               "-o", str(out_json)])
    assert rc == 0
    cap = capsys.readouterr()
    warnings = [ln for ln in cap.err.splitlines() if ln.startswith("flexsid: warning: ")]
    assert len(warnings) == 1 and "not self-equilibrated" in warnings[0] and "mz = -20 N m" in warnings[0]
    lines = cap.out.splitlines()
    assert any(ln.startswith("resultant of the loads (fx, fy) = (0, -10) N, mz = -20 N m about node '1'")
               and "NOT self-equilibrated" in ln for ln in lines)
    # the reference row is named for what it is, not after the paper's equation
    assert "eq.(7)" not in cap.out and "eq. (7)" not in cap.out
    assert any(ln.startswith(REFERENCE_LABEL) for ln in lines)
    assert f"wrote comparison (JSON): {out_json}" in lines
    data = json.loads(out_json.read_text())
    assert data["reference_label"] == REFERENCE_LABEL
    assert data["loadcase"]["equilibrium"]["moment_nm"] == pytest.approx(-20.0)


def test_frequency_summary_separates_eigenmodes_from_static_modes(beam, capsys):
    comp = compare(beam, ["C5", "C7"])
    c5, c7 = comp.sets
    assert c7.mode_types.count("eigen") == 6 and c7.mode_types.count("static") == 2
    fs = c7.frequency_summary()
    # the six eigenmodes of C7 are exact Ritz vectors: their frequencies are the FE ones
    assert fs["eigen"]["count"] == 6 and fs["eigen"]["max_rel_error"] < 1e-6 and fs["eigen"]["min_mac"] > 1 - 1e-9
    # over all its Ritz modes the set would read as far off: the static ones have no FE partner
    ok = c7.fe_mode_index >= 0
    assert np.max(np.abs(c7.frequencies_hz[ok] / c7.fe_frequencies_hz[ok] - 1)) > 0.5
    assert fs["static"]["count"] == 2 and len(fs["static"]["rayleigh_hz"]) == 2
    assert c5.frequency_summary()["eigen"]["count"] == 0  # static modes only
    assert main(["compare", "paper_beam", "--modesets", "C5,C7"]) == 0
    out = capsys.readouterr().out.splitlines()
    row = next(ln.split() for ln in out if ln.split()[:1] == ["C7"])
    # set frame nq | n f1 FE-f1 max-err min-MAC | n Rayleigh...
    assert row[3] == "6" and float(row[6]) < 1e-6 and float(row[7]) > 0.9999 and row[8] == "2"
    row5 = next(ln.split() for ln in out if ln.split()[:1] == ["C5"])
    assert row5[3] == "0" and row5[4:8] == ["-"] * 4 and row5[8] == "2"
    assert any("Rayleigh" in ln for ln in out)


def test_output_options_and_help(tmp_path, capsys):
    csv, png = tmp_path / "f.csv", tmp_path / "f.png"
    assert main(["compare", "paper_beam", "--modesets", "C7", "--load", "paper_config2", "--json",
                 str(tmp_path / "a.json"), "--csv", str(csv), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    for what, p in (("comparison (JSON)", tmp_path / "a.json"), ("internal forces (CSV)", csv),
                    ("internal forces (PNG)", png)):
        assert f"wrote {what}: {p}" in out and p.is_file()
    assert csv.read_text().splitlines()[0] == "x_m,fe_Fn_N,fe_Lb_Nm,C7_Fn_N,C7_Lb_Nm"
    with pytest.raises(SystemExit):
        main(["compare", "--help"])
    helptext = capsys.readouterr().out
    assert "-o OUT.json, --output OUT.json, --json OUT.json" in " ".join(helptext.split())


def _drawn(fig):
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def test_figure_has_a_legend_per_row_outside_the_data(beam):
    import matplotlib.pyplot as plt

    comp = compare(beam, ["C1", "C5", "C7"], read_loadcase("paper_config2"))
    fig = figure_internal_forces(comp)
    try:
        r = _drawn(fig)
        axes = np.array(fig.axes).reshape(3, 2)
        boxes = [ax.get_window_extent(r) for ax in fig.axes]
        for s, (left, right) in zip(comp.sets, axes):
            leg = right.get_legend()
            assert leg is not None and left.get_legend() is None
            texts = [t.get_text() for t in leg.get_texts()]
            assert texts == ["FE reference", f"{s.name} ({s.nq} shapes)", REFERENCE_LABEL]
            lb = leg.get_window_extent(r)
            assert not any(lb.overlaps(b) for b in boxes)  # outside every panel's data area
            assert left.get_title(loc="left").startswith(f"{s.name}: {s.nq} shapes")
            assert left.get_ylabel() == "$F_n$ [N]" and right.get_ylabel() == "$L_b$ [N m]"
        # no boundary-value marker under a legend or a title, every one inside the figure
        covers = [ax.get_legend().get_window_extent(r) for ax in axes[:, 1]]
        covers += [ax.title.get_window_extent(r) for ax in fig.axes if ax.get_title()]
        covers += [ax._left_title.get_window_extent(r) for ax in fig.axes if ax.get_title(loc="left")]
        fb = fig.bbox
        for ax in fig.axes:
            marks = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
            assert len(marks) == 1
            for x, y in ax.transData.transform(marks[0].get_xydata()):
                assert fb.x0 < x < fb.x1 and fb.y0 < y < fb.y1
                assert not any(c.contains(x, y) for c in covers)
                b = ax.get_window_extent(r)
                assert b.x0 < x < b.x1 and b.y0 < y < b.y1  # inside the axes (margins), not on a spine
    finally:
        plt.close(fig)


def test_round_off_curve_is_drawn_flat(beam, write):
    import matplotlib.pyplot as plt

    comp = compare(beam, ["C7"], read_loadcase(write("axial.toml", AXIAL)))
    st, ref = comp.sets[0].static, comp.reference[comp.sets[0].support]
    # an axial pull bends nothing: L_b is zero up to round-off (as a 2D model's section cuts give it)
    noise = 1e-12 * np.sin(np.arange(st["Lb"].size))
    st["Lb"] = st["Lb"] + noise
    st["fe_Lb"] = st["fe_Lb"] - noise
    ref["nodal_Lb"] = ref["nodal_Lb"] + 3e-13 * np.cos(np.arange(ref["nodal_Lb"].size))
    fig = figure_internal_forces(comp)
    try:
        _drawn(fig)
        fn_ax, lb_ax = fig.axes
        lo, hi = lb_ax.get_ylim()
        # fixed around zero with a span set by the loads (5 % of F_n x l = 100 N x 2 m), not the noise
        assert lo == pytest.approx(-10.0) and hi == pytest.approx(10.0)
        lo, hi = fn_ax.get_ylim()  # F_n = 100 N everywhere: flat too, about its value
        assert lo == pytest.approx(95.0) and hi == pytest.approx(105.0)
        assert lb_ax.yaxis.get_offset_text().get_text() == ""  # no "1e-12" offset above the axis
    finally:
        plt.close(fig)
    # a curve that varies does get autoscaled
    assert flat_limits(np.array([0.0, 1e-3]), 200.0) is None
    assert flat_limits(np.array([3e-13, -2e-13]), 200.0) == (-10.0, 10.0)
