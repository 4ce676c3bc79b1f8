"""MBDyn FEM files (format ``mbdyn``, flexsid/sid_mbdyn.py): every record group of a written file against
the SID, the read-back SID, ``flexsid export --check``, hand-written files (lumped masses against their
own RECORD GROUP 12, free formatting), malformed files, node-label mapping, and a run from a .fem body."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

import flexsid.sid_mbdyn as mb
from flexsid.cli import main
from flexsid.errors import InputError
from flexsid.sid import GROUP_INERTIA, GROUP_STIFFENING, formats, read, write_sid_hdf5
from preprocess.model_file import load_model
from reducer.reduce import reduce

DATA = Path(__file__).parent / "data" / "mbdyn"
EXACT = 1e-15  # relative: 17 significant digits read back bit for bit; sums of a few products round at ~1e-16


@pytest.fixture(scope="module")
def beam2d():
    return reduce(load_model("paper_beam_2d"), "C1", fields=False)


@pytest.fixture(scope="module")
def blade():
    return reduce(load_model("blade3d"), "blade3d_tangent", fields=False)


def _rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    scale = max(float(np.abs(b).max(initial=0.0)), 1e-300)
    return float(np.abs(a - b).max(initial=0.0)) / scale


def _m1(t, n):
    return np.zeros((t.nrow, t.ncol, n)) if t.M1 is None else t.M1


@pytest.mark.parametrize("name", ["beam2d", "blade"])
def test_every_record_group_of_a_written_file(name, request, tmp_path):
    sid = request.getfixturevalue(name)
    n, nodes = sid.nq, list(sid.frames.values())
    path = mb.write_mbdyn(sid, tmp_path / "body.fem")
    text = path.read_text()
    fem = mb.read_fem(path)
    groups = [int(g) for g in re.findall(r"^\*\* RECORD GROUP (\d+),", text, re.M)]
    assert groups == [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 14, 15, 16, 17, 18, 19]  # no lumped masses, no damping
    assert text.rstrip().endswith("** END OF FILE")
    # RG 1-7: header, labels, zero initial values, node positions
    assert re.search(rf"^\s+REV0\s+{len(nodes)}\s+{n}\s+0\s+0\s+0$", text, re.M)
    assert fem.labels == list(sid.frames)
    assert not np.any(fem.q0) and not np.any(fem.qd0)
    assert np.array_equal(fem.xyz, np.array([nd.origin.M0[:, 0] for nd in nodes]))
    # RG 8: translations and rotations per node and mode
    for p, nd in enumerate(nodes):
        assert np.array_equal(fem.shapes[p, :3], nd.phi.M0) and np.array_equal(fem.shapes[p, 3:], nd.psi.M0)
    # RG 9, 10 exactly; no RG 13 for an undamped SID
    assert np.array_equal(fem.Me, sid.Me.M0) and np.array_equal(fem.Ke, sid.Ke.M0) and fem.De is None
    # RG 12: mass, centre of mass, J about it; shifted back with the parallel-axis theorem
    m, c, Jcg = fem.inertia
    assert m == sid.mass and _rel(m * c, sid.mdCM.M0[:, 0]) < EXACT
    assert _rel(Jcg + m * (c @ c * np.eye(3) - np.outer(c, c)), sid.J.M0) < EXACT
    # RG 14, 15: Inv3 = Ct0^T = int Phi dm, Inv4 = Cr0^T
    assert np.array_equal(fem.inv3, sid.Ct.M0.T) and np.array_equal(fem.inv4, sid.Cr.M0.T)
    # RG 16: Inv8_j + Inv8_j^T = J.M1_j (the SID's own first-order inertia, docs/sid.md)
    assert _rel(fem.inv8 + fem.inv8.transpose(1, 0, 2), _m1(sid.J, n)) < 1e-12
    # RG 17: Inv5[:, j, k] = int Phi_j x Phi_k dm, antisymmetric, = mass part of Cr.M1[k, :, j]
    geo = sid.groups[GROUP_STIFFENING]
    assert _rel(fem.inv5, -fem.inv5.transpose(0, 2, 1)) < 1e-12
    assert _rel(fem.inv5.transpose(2, 0, 1), _m1(sid.Cr, n) - geo["Cr"]) < 1e-12
    # RG 18: Inv9_jk = int Phi_j~ Phi_k~ dm, so -tr(Inv9_jk) / 2 = int Phi_j . Phi_k dm = Me (no rotary inertia)
    assert _rel(-0.5 * np.einsum("aajk->jk", fem.inv9), sid.Me.M0) < 1e-9
    # RG 19: all 12 + 6 n matrices; K0w, K0r the geometric parts, K0t = Ct.M1, K0F = -phi.M1, K0M = -psi.M1
    assert sorted(fem.stiff) == list(range(1, 13 + 6 * len(nodes)))
    # (the geometric parts are differences of the total and the mass part: round-off of the total's size)
    oe_scale, cr_scale = np.abs(sid.Oe.M1).max(), np.abs(sid.Cr.M1).max()
    for i in range(6):
        assert np.abs(fem.stiff[1 + i] - geo["Oe"][:, i, :]).max() < 1e-14 * oe_scale
    for a in range(3):
        assert np.abs(fem.stiff[7 + a] - geo["Cr"][:, a, :]).max() < 1e-14 * cr_scale
        assert np.array_equal(fem.stiff[10 + a], _m1(sid.Ct, n)[:, a, :])
    for p, nd in enumerate(nodes):
        for d in range(3):
            assert np.array_equal(fem.stiff[13 + 6 * p + d], -_m1(nd.phi, n)[d])
            assert np.array_equal(fem.stiff[16 + 6 * p + d], -_m1(nd.psi, n)[d])
    # 17 significant digits in every real number
    assert all(len(x.lstrip("-").split("e")[0].replace(".", "")) == 17 for x in re.findall(r"-?\d\.\d+e[+-]\d+", text))


@pytest.mark.parametrize("name", ["beam2d", "blade"])
def test_read_back_gives_the_sid(name, request, tmp_path):
    sid = request.getfixturevalue(name)
    back = read(mb.write_mbdyn(sid, tmp_path / "body.fem"))
    assert back.nq == sid.nq and back.mass == sid.mass and back.frame_type == sid.frame_type
    assert back.refmod.ielastq == sid.refmod.ielastq and list(back.frames) == list(sid.frames)
    for obj in ("mdCM", "J", "Ct", "Cr", "Me", "Gr", "Ge", "Oe", "Ke", "De"):
        t, u = getattr(sid, obj), getattr(back, obj)
        assert _rel(u.M0, t.M0) < 1e-14 if np.any(t.M0) else not np.any(u.M0), obj
        if t.M1 is not None and np.any(t.M1):
            assert _rel(u.M1, t.M1) < 1e-14, obj
    for lb, nd in sid.frames.items():
        for obj in ("origin", "phi", "psi", "AP"):
            t, u = getattr(nd, obj), getattr(back.frames[lb], obj)
            assert np.array_equal(t.M0, u.M0), (lb, obj)
            assert np.array_equal(_m1(t, sid.nq), _m1(u, sid.nq)), (lb, obj)
    assert _rel(back.groups[GROUP_INERTIA]["A"], sid.groups[GROUP_INERTIA]["A"]) < 1e-14


def test_export_check_in_process(beam2d, tmp_path, capsys):
    src = write_sid_hdf5(beam2d, tmp_path / "beam.sid.h5")
    out = tmp_path / "beam.fem"
    assert main(["export", str(src), "--format", "mbdyn", "-o", str(out), "--check"]) == 0
    table = capsys.readouterr().out
    assert "check passed: 15 quantities agree, 1 not carried" in table
    assert re.search(r"modal_stresses .*not carried", table)
    assert main(["validate", str(out)]) == 0 and main(["info", str(out)]) == 0


def test_written_rg12_matches_the_closed_form(beam2d, tmp_path):
    """paper_beam_2d is a rectangle L x h of m = rho A L = 8400 * 6e-4 * 2 = 10.08 kg with the body origin at
    its end: RG 12 must hold the centre (L/2, 0, 0) and J_cg = m diag(h^2, L^2, L^2 + h^2) / 12 (quad9's
    consistent mass integrates x^2, y^2 exactly)."""
    m, c, Jcg = mb.read_fem(mb.write_mbdyn(beam2d, tmp_path / "b.fem")).inertia
    L, h, mass = 2.0, 0.003, 8400.0 * 6e-4 * 2.0
    assert abs(m - mass) < 1e-12 * mass
    assert np.abs(c - [L / 2, 0, 0]).max() < 1e-12
    assert _rel(Jcg, mass / 12 * np.diag([h * h, L * L, L * L + h * h])) < 1e-9


def test_hand_written_lumped_masses_match_their_rg12():
    """tests/data/mbdyn/lumped_masses.fem: mass, centre of mass and inertia recomputed from the lumped
    masses (RG 11) and the node coordinates equal RG 12 (computed by hand in the file's comments), the
    modal mass recomputed from RG 11 and the shapes equals RG 9, Inv3 = sum m_i U_i by hand."""
    fem = mb.read_fem(DATA / "lumped_masses.fem")
    inv = mb.lumped_invariants(fem.xyz, fem.shapes, fem.lumped)
    m, c, Jcg = fem.inertia
    assert inv["mass"] == m == 4.0
    assert np.allclose(inv["S"] / inv["mass"], c, rtol=0, atol=1e-15)
    assert np.allclose(mb.j_shift(-m, c, inv["J"]), Jcg, rtol=0, atol=1e-14)
    assert np.allclose(inv["J"], np.diag([8.1, 4.2, 12.3]), rtol=0, atol=1e-14)
    assert np.array_equal(np.einsum("aakl->kl", inv["A"]), fem.Me)  # rotating node hub has no inertia
    assert np.array_equal(inv["inv3"], [[0, 2], [0, 0], [3, 0]])
    sid = read(DATA / "lumped_masses.fem")
    assert list(sid.frames) == ["A", "B", "C", "hub"] and np.array_equal(sid.De.M0, np.diag([0.06, 0.4]))
    assert sid.conventions["mass_objects"].startswith("inertia: RECORD GROUP 12; inv3: RECORD GROUP 11")
    assert np.allclose(sid.mdCM.M0[:, 0], [2, 4, 0], atol=1e-15)
    assert main(["validate", str(DATA / "lumped_masses.fem")]) == 0


def test_lumped_masses_alone_give_the_inertia(tmp_path):
    """Without RG 12 the reader takes mass, centre and J from RG 11, as MBDyn does."""
    text = (DATA / "lumped_masses.fem").read_text()
    head, tail = text.split("** RECORD GROUP 12", 1)
    no12 = head + "** RECORD GROUP 13" + tail.split("** RECORD GROUP 13", 1)[1]
    sid = mb.from_text(no12, "no12.fem")
    assert sid.mass == 4.0 and np.allclose(sid.J.M0, np.diag([8.1, 4.2, 12.3]), atol=1e-14)
    assert sid.conventions["mass_objects"].startswith("inertia: RECORD GROUP 11")


def test_free_format_rejected_mode_and_rigid_inertia():
    fem = mb.read_fem(DATA / "rigid_inertia_free_format.fem")
    assert fem.labels == ["root", "tip"] and fem.nq == 2 and fem.q0 is None
    assert np.array_equal(fem.shapes[1, :, 0], [0, 0.1, 0, 0, 0, 0.05])  # the rejected mode of 9s is skipped
    assert np.array_equal(fem.shapes[1, :, 1], [0, 0, 0.25, 0, 0, 0])
    sid = read(DATA / "rigid_inertia_free_format.fem")
    # J about the origin = J_cg + m |c|^2 for the transverse axes: 4.5 + 6 * 1.5^2 = 18
    assert np.allclose(sid.J.M0, np.diag([0.01, 18.0, 18.0]), rtol=0, atol=1e-13)
    assert np.allclose(sid.mdCM.M0[:, 0], [9.0, 0, 0]) and not np.any(sid.Ct.M0)  # no invariants: zero coupling
    assert GROUP_STIFFENING not in sid.groups and sid.frequencies_hz[0] == pytest.approx(1.0, rel=1e-15)


def test_labels_unfit_for_mbdyn_are_mapped_and_restored(beam2d, tmp_path):
    import copy

    sid = copy.deepcopy(beam2d)
    sid.frames = {lb: nd for lb, nd in zip(["root node", "mid", "tip;1"], sid.frames.values())}
    path = mb.write_mbdyn(sid, tmp_path / "m.fem")
    assert mb.read_fem(path).labels == ["1", "2", "3"]
    assert '** flexsid node labels = ["root node", "mid", "tip;1"]' in path.read_text()
    assert list(read(path).frames) == ["root node", "mid", "tip;1"]


GOOD = (DATA / "lumped_masses.fem").read_text()


@pytest.mark.parametrize("edit, expect", [
    (lambda t: t.replace("  3.0 0.0\n  0.0 2.0", "  3.0 0.0\n  0.0 2,0"), r"line 47: RECORD GROUP 9: '2,0' is not a finite"),
    (lambda t: t.replace("  30.0 0.0\n  0.0 200.0", "  30.0 0.0\n  0.0"), r"RECORD GROUP 10: expected 4 numbers"),
    (lambda t: t.replace("** RECORD GROUP 9,", "** RECORD GROUP 99,"), r"RECORD GROUP 99: is not a record group"),
    (lambda t: t.replace("** RECORD GROUP 9,", "** RECORD GROUP 10,"), r"RECORD GROUP 10: is given twice"),
    (lambda t: t.replace("** RECORD GROUP 9,", "** RECORD GROUP 2,"), r"RECORD GROUP 2: is given twice"),
    (lambda t: t.replace("REV0         4", "REV0 1000000000"), r"above the limit of"),
    (lambda t: t.replace("REV0         4         2", "REV0         4      2000000"), r"above the limit of"),
    (lambda t: t.replace("  A B C hub", "  A B A hub"), r"node label 'A' is given twice"),
    (lambda t: t.replace("  0.06 0.0", "  nan 0.0"), r"'nan' is not a finite number"),
    (lambda t: t.split("** RECORD GROUP 9")[0], r"lacks RECORD GROUP 9, 10"),
    (lambda t: t.replace("** RECORD GROUP 1,", "** RECORD GROUP one,"), r"cannot read the record group number"),
    (lambda t: t.replace("** RECORD GROUP 1,", "** RECORDS 1,"), r"RECORD GROUP 2: comes before RECORD GROUP 1"),
    (lambda t: "just text\n", r"has no '\*\* RECORD GROUP 1' line"),
    (lambda t: t.replace("** END OF FILE", "** RECORD GROUP 19\n 1\n 40\n 0 0 0 0\n** END OF FILE"),
     r"RECORD GROUP 19: a stress-stiffening index \(1\.\.36"),
    (lambda t: t.replace("  4.1 2.0 0.0\n  2.0 3.2", "  4.1 2.0 0.0\n  2.5 3.2"), r"inertia tensor is not symmetric"),
])
def test_malformed_files_give_one_line(edit, expect, tmp_path):
    path = tmp_path / "bad.fem"
    path.write_text(edit(GOOD))
    with pytest.raises(InputError) as exc:
        read(path)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("bad.fem: ") and re.search(expect, msg), msg
    assert main(["info", str(path)]) == 1


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read(tmp_path / "none.fem")
    (tmp_path / "d.fem").mkdir()
    with pytest.raises(InputError, match="not a regular file"):
        read(tmp_path / "d.fem")


def test_registered_as_mbdyn():
    fmt = formats()["mbdyn"]
    assert fmt.suffixes == (".fem",) and fmt.reader is mb.read_mbdyn and fmt.writer is mb.write_mbdyn
    assert "modal_stresses" not in fmt.carries and "inertia_second_order" in fmt.carries


def test_run_a_system_with_a_fem_body(tmp_path, capsys):
    """cantilever_flexible's static analysis with the body as .fem and as .sid.h5: same tip deflection
    (every object the static equilibrium uses reads back to 1e-16; tolerance 1e-12 of the deflection)."""
    sid = reduce(load_model("paper_beam"), "T2", fields=False)
    tips = []
    for body in (write_sid_hdf5(sid, tmp_path / "t2.sid.h5"), mb.write_mbdyn(sid, tmp_path / "t2.fem")):
        out = tmp_path / f"{body.suffix}.json"
        assert main(["-q", "run", "cantilever_flexible", "--analysis", "loaded", "--param", f"sid_file={body}",
                     "-o", str(out)]) == 0
        tips.append(json.loads(out.read_text())["analyses"]["loaded"]["final"]["outputs"]["tip"][1])
    assert abs(tips[1] - tips[0]) <= 1e-12 * abs(tips[0]) and abs(tips[0]) > 0.04  # -0.0423 m under 0.5 N
