"""flexsid export: a model input reduced in memory, --check reading back every carried quantity, and a
read-back that differs is reported as a failed row (exit 1), not passed."""

import numpy as np
import pytest

from flexsid.cli import main
from flexsid.export_check import compare, table
from flexsid.sid import EXPORT_QUANTITIES, GROUP_INERTIA, format_for, read


@pytest.fixture(scope="module")
def beam_sid(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp") / "beam.sid.h5"
    assert main(["-q", "reduce", "paper_beam_2d", "--modeset", "C1", "-o", str(out)]) == 0
    return out


def test_sid_fem_check_passes_and_lists_what_it_drops(beam_sid, tmp_path, capsys):
    out = tmp_path / "beam.SID_FEM"
    assert main(["export", str(beam_sid), "--format", "sid_fem", "-o", str(out), "--check"]) == 0
    text = capsys.readouterr().out
    assert "check passed" in text
    for q in EXPORT_QUANTITIES:
        assert q in text
    assert "inertia_second_order" in text and "not carried by sid_fem" in text


def test_model_input_is_reduced_with_its_modeset(tmp_path, capsys):
    out = tmp_path / "blade.sid.h5"
    assert main(["export", "blade3d", "--modeset", "blade3d_tangent", "--format", "hdf5", "-o", str(out),
                 "--check"]) == 0
    sid = read(out)
    assert sid.nq == 13 and sid.dim == 3
    A = sid.groups[GROUP_INERTIA]["A"]  # Me = sum_a A_aa: the side group holds the same integrals
    assert np.allclose(np.einsum("aakl->kl", A), sid.Me.M0, rtol=0, atol=1e-12 * np.abs(sid.Me.M0).max())


def test_a_model_without_modeset_is_one_line(tmp_path, capsys):
    rc = main(["export", "blade3d", "--format", "hdf5", "-o", str(tmp_path / "x.sid.h5")])
    err = capsys.readouterr().err
    assert rc != 0 and "--modeset" in err and "Traceback" not in err
    assert not (tmp_path / "x.sid.h5").exists()


def test_a_changed_quantity_fails_its_row(beam_sid):
    ref = read(beam_sid)
    back = read(beam_sid)
    back.Ke.M0[0, 0] *= 1 + 1e-6
    rows = {r.quantity: r for r in compare(ref, back, format_for("x.sid_fem", "sid_fem"))}
    assert rows["modal_stiffness"].ok is False and rows["modal_stiffness"].error == pytest.approx(1e-6, rel=1e-3)
    assert rows["frequencies"].ok is False
    assert rows["mass"].ok is True
    assert rows["inertia_second_order"].ok is None
    assert "FAILED" in table(list(rows.values()))


def test_check_of_a_format_without_reader_is_refused_before_writing(beam_sid, tmp_path, capsys):
    out = tmp_path / "b.vtu"
    assert main(["export", str(beam_sid), "--format", "vtu", "-o", str(out), "--check"]) == 2
    assert "no reader" in capsys.readouterr().err and not out.exists()
