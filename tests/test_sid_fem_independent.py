"""SID_FEM text written by other tools, read by flexsid (tests/data/sid_fem_independent/README.md).

- welib (ebranlard/welib, ``welib.yams.sid.Beam2SID`` and its ``str(SID)`` text): a 2 m cantilever of 10
  frame elements, three bending modes. flexsid reads the text as welib's own arrays (saved beside it in
  full precision), and flexsid's SID of the same beam (welib_beam.toml) equals welib's object by object
  once welib's tip normalisation is undone; the conventions that differ are tested one by one.
- PY_SID files shipped with EMBS_ModelicaLib (vwaurich/EMBS_ModelicaLib): read by info / validate, the
  frequencies the files name against sqrt(Ke/Me), and the one identity they break.
- EMBS_ModelicaLib's C reader (ReadSID_C.h): its parsing rules, restated here, read flexsid's writer
  output back to flexsid's numbers.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from flexsid.cli import main
from flexsid.errors import InputError
from flexsid.sid_fem import M1_ROW_COL_MODE, M1_ROW_MODE_COL, from_sid_fem, read_sid_fem, to_sid_fem

DATA = Path(__file__).parent / "data" / "sid_fem_independent"
WELIB = DATA / "welib_cantilever.SID_FEM"
BODY = ("mdCM", "J", "Ct", "Cr", "Me", "Gr", "Ge", "Oe", "ksigma", "Ke", "De")
NODE = ("origin", "phi", "psi", "AP")
# welib writes '{:.6f}': every number is off by at most half a unit of the 6th decimal
WELIB_ROUNDING = 5e-7 * (1 + 1e-9)
L, EI, F = 2.0, 2.1e11 * 1e-8, 0.5  # m, N m^2, N (welib_beam.toml, welib_tip_load.toml)


@pytest.fixture(scope="module")
def welib_text():
    return read_sid_fem(WELIB)


@pytest.fixture(scope="module")
def welib_arrays():
    with np.load(DATA / "welib_cantilever.npz") as z:
        return dict(z)


@pytest.fixture(scope="module")
def flexsid_sid():
    from preprocess.model_file import load_model
    from reducer.reduce import reduce

    return reduce(load_model(DATA / "welib_beam.toml"), DATA / "welib_bending3.toml", fields=False)


def _objects(sid):
    out = {n: getattr(sid, n) for n in BODY}
    for label, node in sid.frames.items():
        out.update({f"frame/{label}/{k}": getattr(node, k) for k in NODE})
    return out


# ------------------------------------------------------------------------------------------
# welib: the text against welib's own arrays
# ------------------------------------------------------------------------------------------

def test_welib_text_reads_as_welib_arrays(welib_text, welib_arrays):
    """Every M0 and M1 of the text equals welib's in-memory array to the 6 decimals welib writes;
    welib's M1 axes in memory are (row, col, mode), flexsid's too."""
    assert welib_text.provenance["sid_fem_m1_order"] == M1_ROW_COL_MODE
    assert list(welib_text.frames) == [str(i) for i in range(1, 12)] and welib_text.nq == 3
    assert abs(welib_text.mass - welib_arrays["mass"]) <= WELIB_ROUNDING
    for name, t in _objects(welib_text).items():
        np.testing.assert_allclose(t.M0, welib_arrays[f"{name}.M0"], rtol=0, atol=WELIB_ROUNDING, err_msg=name)
        if f"{name}.M1" in welib_arrays:
            np.testing.assert_allclose(t.M1, welib_arrays[f"{name}.M1"], rtol=0, atol=WELIB_ROUNDING, err_msg=name)
        else:
            assert t.M1 is None or not np.any(t.M1), name


def test_welib_m1_index_order_is_row_col_mode(welib_text):
    """welib writes m1(row, col, mode), SIMPACK-style text m1(row, mode, col): node 2's origin lists
    m1(row, 1, k) for the three modes k (a 3 x 1 object has no column 2 or 3; welib writes zeros too)."""
    block = WELIB.read_text().split("new node = 2\n")[1].split("end origin")[0]
    entries = {tuple(int(i) for i in m[0].split(",")): float(m[1])
               for m in re.findall(r"m1\(([\d ,]+)\)\s*=\s*(\S+)", block)}
    assert {i[1] for i in entries} == {1} and {i[2] for i in entries} == {1, 2, 3}  # (row, col 1, mode)
    assert {i for i, v in entries.items() if v} == {(2, 1, 1), (2, 1, 2), (2, 1, 3)}  # u_y of node 2
    for (row, col, mode), v in entries.items():
        assert welib_text.frames["2"].origin.M1[row - 1, col - 1, mode - 1] == v
    # the same lines under a SIMPACK header are read as (row, mode, col) and refused: column 3 of 3 x 1
    head = "   11   3    :No. nodes, No. modes:welib text under a header\n"
    with pytest.raises(InputError, match=r"frame/1/origin: m1\(1, 1, 2\) lies outside 3 x 3 x 1"):
        from_sid_fem(head + WELIB.read_text(), "headed.SID_FEM")


def test_welib_j_is_3x3_and_other_layout_differences(welib_text):
    """welib's J block is 3 x 3, structure 2, lower triangle of M0 (SIMPACK text: 6 x 1); its zero
    blocks (ksigma, De, structure 0) list zero m0 entries; Me, Ke, Ge, De say nq = 0."""
    text = WELIB.read_text()
    j = text.split("\nJ\n")[1].split("end J")[0]
    assert re.search(r"nrow\s*=\s*3\n\s*ncol\s*=\s*3", j) and "structure    = 2" in j
    assert not re.search(r"m0\( 1, 2\)", j)  # lower triangle only
    assert np.array_equal(welib_text.J.M0, welib_text.J.M0.T)
    ks = text.split("\nksigma\n")[1].split("end ksigma")[0]
    assert "structure    = 0" in ks and "m0( 1, 1)    = 0.000000" in ks
    assert re.search(r"\nMe\n(?:.*\n){3}\s*nq\s*=\s*0\n", text)
    assert not text.startswith("    ") and text.splitlines()[0] == "part"  # no header line


def test_welib_rounding_breaks_one_identity_at_1e_7(tmp_path):
    """validate's default rtol 1e-8 is finer than welib's 6 decimals: Gr_k + Gr_k^T = 2 J.M1_k misses
    by 1.5e-7 relative (|Gr| ~ 6.8: half a unit of the 6th decimal is 7e-8 relative); 1e-6 passes."""
    out = tmp_path / "v.json"
    assert main(["-q", "validate", str(WELIB), "-o", str(out)]) == 1
    failed = [c for c in json.loads(out.read_text())["checks"] if not c["ok"]]
    assert [c["name"] for c in failed] == ["Gr_k + Gr_k^T = 2 J.M1_k"]
    assert main(["-q", "validate", str(WELIB), "--rtol", "1e-6"]) == 0


# ------------------------------------------------------------------------------------------
# welib against flexsid's SID of the same beam
# ------------------------------------------------------------------------------------------

def _welib_in_flexsid_scaling(name: str, M, s: np.ndarray, axis_kind: str):
    """welib's array with each mode k multiplied by s_k (welib: tip displacement 1; flexsid: unit
    modal mass, so flexsid's mode = s_k * welib's mode with s_k flexsid's tip displacement)."""
    M = M.copy()
    nq = len(s)
    if name in ("Ct", "Cr", "Oe", "ksigma", "Me", "Ke", "De", "Ge"):
        M = M * s.reshape(nq, *[1] * (M.ndim - 1))  # rows are modes
    if name in ("Me", "Ke", "De"):
        M = M * s[None, :]
    if name in ("Gr", "Ge") and axis_kind == "M0":
        M = M * np.repeat(s, 3)[None, :]  # column blocks of 3 per mode
    if name.endswith(("/phi", "/psi")):
        M = M * s[None, :, *([None] if axis_kind == "M1" else [])]
    if axis_kind == "M1":
        M = M * s  # the mode axis (last)
    return M


def test_welib_sid_is_flexsids_sid_of_the_same_beam(flexsid_sid, welib_arrays):
    """Same elements (cubic Hermite, consistent mass, no rotary inertia), same 10-element mesh: the
    eigenfrequencies agree to 1e-12 relative, and every object but welib's J_xx agrees to 1e-8 of its
    largest entry once the modes are scaled alike. The 1e-8: welib solves the unreduced clamped system
    with scipy.linalg.eig (general, not symmetric) whose eigenvalues span ~1e13 (the stiff axial and
    torsion DOFs it keeps), so its eigenvectors carry ~1e-9 relative noise (measured: at most 3.3e-9,
    on Me, over the 74 arrays compared; frequencies 2.7e-13; its Ke = Se^T K Se has off-diagonal noise
    3e-4 on 2.5e5)."""
    f = np.sqrt(np.diag(flexsid_sid.Ke.M0) / np.diag(flexsid_sid.Me.M0)) / (2 * np.pi)
    np.testing.assert_allclose(f, welib_arrays["freq"], rtol=1e-12)
    s = flexsid_sid.frames["11"].phi.M0[1]  # flexsid's tip displacement per mode (welib's is 1)
    np.testing.assert_allclose(welib_arrays["frame/11/phi.M0"][1], 1.0, rtol=1e-14)
    checked, flexsid_only = [], []
    for name, t in _objects(flexsid_sid).items():
        for kind, mine in (("M0", t.M0), ("M1", t.M1)):
            key = f"{name}.{kind}"
            if key not in welib_arrays:
                if name.endswith("/phi") and kind == "M1":  # welib: the end-force stiffening of the tip only
                    if np.any(mine):
                        flexsid_only.append(name.split("/")[1])
                    continue
                assert mine is None or not np.any(mine), key  # welib writes order 0 only where flexsid has no M1
                continue
            theirs = _welib_in_flexsid_scaling(name, welib_arrays[key], s, kind)
            if mine is None:
                mine = np.zeros_like(theirs)
            if name == "J" and kind == "M0":
                # welib's frame3dlin puts the element mass (not a polar inertia) on the torsion DOF: J_xx = m
                assert theirs[0, 0] == pytest.approx(welib_arrays["mass"], rel=1e-12) and mine[0, 0] == 0.0
                theirs[0, 0] = 0.0
            scale = max(np.abs(mine).max(), np.abs(theirs).max(), 1e-300)
            np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-8 * scale, err_msg=key)
            checked.append(key)
    # the stiffening in M1: Ct (axial acceleration), Oe (spin), phi of the tip node (end force)
    assert {"Ct.M1", "Oe.M1", "frame/11/phi.M1", "J.M1", "frame/6/AP.M1"} <= set(checked)
    assert np.abs(welib_arrays["Ct.M1"]).max() > 10 and np.abs(welib_arrays["frame/11/phi.M1"]).max() > 1
    # flexsid keeps phi.M1 (a node force's stiffening) at every node that moves, welib at the tip only
    assert flexsid_only == [str(i) for i in range(2, 11)]


def test_modal_mass_normalisation_differs(welib_text, flexsid_sid):
    """welib: each mode's tip displacement is 1 (normalize_to_last), Me = diag(1.5); flexsid: Me = I."""
    np.testing.assert_allclose(welib_text.frames["11"].phi.M0[1], 1.0, atol=WELIB_ROUNDING)
    np.testing.assert_allclose(np.diag(welib_text.Me.M0), [1.499995, 1.499802, 1.498496], atol=WELIB_ROUNDING)
    np.testing.assert_allclose(flexsid_sid.Me.M0, np.eye(3), rtol=0, atol=1e-15)


def test_run_on_the_welib_text(tmp_path):
    """flexsid run of a system file naming welib's text: the static tip deflection under 0.5 N is
    (a) the three-mode sum F sum_k phi_k(L)^2 / Ke_kk from welib's full-precision arrays, to 1e-6
    (the text's 6 decimals), (b) flexsid's own SID of the beam in the same system, to 1e-6, and (c)
    F L^3 / (3 EI) times the three-mode share of the cantilever's static flexibility,
    sum_k 12 / (beta_k L)^4 = 0.998556 (beta_k L = 1.8751, 4.6941, 7.8548), to 1e-5 (10 elements)."""
    system = DATA / "welib_tip_load.toml"
    tips = {}
    for key, sid in (("welib", WELIB), ("flexsid", tmp_path / "beam.SID_FEM")):
        if key == "flexsid":
            assert main(["-q", "export", str(DATA / "welib_beam.toml"), "--modeset", str(DATA / "welib_bending3.toml"),
                         "--format", "sid_fem", "-o", str(sid)]) == 0
        out = tmp_path / f"{key}.json"
        assert main(["-q", "run", str(system), "--param", f"sid={sid}", "--json", str(out), "--no-progress"]) == 0
        tips[key] = json.loads(out.read_text())["analyses"]["loaded"]["final"]["outputs"]["tip"][1]
    with np.load(DATA / "welib_cantilever.npz") as z:
        modal = -F * np.sum(z["frame/11/phi.M0"][1] ** 2 / np.diag(z["Ke.M0"]))
    assert tips["welib"] == pytest.approx(modal, rel=1e-6)
    assert tips["welib"] == pytest.approx(tips["flexsid"], rel=1e-6)
    share = sum(12 / b**4 for b in (1.87510407, 4.69409113, 7.85475744))
    assert share == pytest.approx(0.998556, abs=1e-6)
    assert tips["welib"] == pytest.approx(-F * L**3 / (3 * EI) * share, rel=1e-5)


# ------------------------------------------------------------------------------------------
# PY_SID files (shipped with EMBS_ModelicaLib)
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("file,nodes,names_hz", [
    ("balken1m.SID_FEM", 3, [8.360]),
    ("Beam_3m.SID_FEM", 21, [9.089, 27.028, 56.638, 146.316]),
])
def test_py_sid_files_read_with_their_named_frequencies(file, nodes, names_hz, tmp_path):
    """info reads them; each ielastq name gives the frequency to 3 decimals, which sqrt(Ke/Me)/(2 pi)
    of the file's own Ke and Me (Me = I, structure 4) must round to; PY_SID's German header
    'Koerperkoordinatensystem: Tangentensystem' is the tangent frame."""
    out = tmp_path / "i.json"
    assert main(["-q", "info", str(DATA / file), "-o", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert rec["format"] == "sid_fem" and rec["nq"] == len(names_hz) and len(rec["nodes"]) == nodes
    sid = read_sid_fem(DATA / file)
    assert sid.frame_type == "tangent" and sid.provenance["sid_fem_m1_order"] == M1_ROW_MODE_COL
    assert np.array_equal(sid.Me.M0, np.eye(len(names_hz)))
    f = np.sqrt(np.diag(sid.Ke.M0)) / (2 * np.pi)
    named = [float(re.search(r":\s*([\d.]+) Hz", n).group(1)) for n in sid.refmod.ielastq]
    assert named == names_hz
    np.testing.assert_allclose(f, named, rtol=0, atol=5e-4 + 1e-9)


def test_balken1m_passes_every_identity_and_its_ap_m1_is_skew_psi():
    """PY_SID's one-mode beam: all 31 identities hold at rtol 1e-8, among them AP.M1 = skew(psi) AP0
    (flexsid's AP convention) and Oe.M0 = -J.M1 (xx/2, ..., xy): the Oe columns are in flexsid's
    order (xx, yy, zz, xy, yz, xz) and J's 6 rows (xx, yy, zz, xy, xz, yz)."""
    assert main(["-q", "validate", str(DATA / "balken1m.SID_FEM")]) == 0
    sid = read_sid_fem(DATA / "balken1m.SID_FEM")
    nd = sid.frames["6022"]
    psi = nd.psi.M0[:, 0]
    skew = np.array([[0, -psi[2], psi[1]], [psi[2], 0, -psi[0]], [-psi[1], psi[0], 0]])
    assert np.array_equal(nd.AP.M1[:, :, 0], skew)
    assert sid.Oe.M0[0, 3] == -sid.J.M1[0, 1, 0] and sid.Oe.M0[0, 4] == -sid.J.M1[1, 2, 0]
    assert sid.Oe.M0[0, 5] == -sid.J.M1[0, 2, 0]


def test_beam_3m_oe_m1_is_not_symmetric_in_its_product_columns(tmp_path):
    """PY_SID's 4-mode beam breaks one identity: Oe.M1[k, i, l] = Oe.M1[l, i, k]. The spin-product
    columns (xy, yz, xz) are unsymmetric by up to 100 % of their largest entry; the squares (xx, yy,
    zz) are symmetric to 1e-12. The mass part -int Phi_k^T (w~ w~) Phi_l dm is symmetric in (k, l),
    so this is PY_SID's, not the reader's (m1(row, mode, col) is fixed by the 6 columns > 4 modes)."""
    out = tmp_path / "v.json"
    assert main(["-q", "validate", str(DATA / "Beam_3m.SID_FEM"), "-o", str(out)]) == 1
    rec = json.loads(out.read_text())
    assert [c["name"] for c in rec["checks"] if not c["ok"]] == ["Oe.M1 symmetric in (k, l)"]
    assert (rec["identities_hold"], rec["identities"]) == (120, 121)
    O = read_sid_fem(DATA / "Beam_3m.SID_FEM").Oe.M1
    asym = [np.abs(O[:, i, :] - O[:, i, :].T).max() / np.abs(O[:, i, :]).max() for i in range(6)]
    assert max(asym[:3]) < 1e-12 and min(asym[3:]) > 0.1 and max(asym[3:]) > 0.9


# ------------------------------------------------------------------------------------------
# EMBS_ModelicaLib's reader rules against flexsid's writer
# ------------------------------------------------------------------------------------------

def _embs_real(s: str) -> float:
    """ReadSID_C.h getNextReal: digits, '-' and '.' before 'D' are the base, after it the exponent;
    '+' and 'E' are skipped (so an E exponent would be misread: flexsid writes D)."""
    base, _, exp = s.partition("D")
    keep = lambda t: "".join(c for c in t if c.isdigit() or c in "-.")  # noqa: E731
    return float(keep(base)) * 10.0 ** float(keep(exp) or 0)


def _embs_read(text: str):
    """The parse rules of EMBS_ModelicaLib's ReadSID_C.h, restated: the first two integers of line 1
    are the node and mode counts; objects are found by a substring in the line; the six keys come
    before the entries; m1(r, q, c) is row, mode, col; the structure code is not used (entries only)."""
    lines = text.splitlines()
    nnodes, nmodes = (int(v) for v in re.findall(r"\d+", lines[0])[:2])
    objs, node, label, cur, dims = {}, None, None, None, {}
    for ln in lines[2:]:
        if cur is None:
            if "new node" in ln:
                node = re.findall(r"\d+", ln)[0]
            elif ln.strip() in BODY or (node and ln.strip() in NODE):
                label = ln.strip() if ln.strip() in BODY else f"frame/{node}/{ln.strip()}"
                cur, dims = {}, {}
            continue
        key = ln.split("=")[0].strip()
        if key in ("order", "nrow", "ncol", "nq", "nqn", "structure"):
            dims[key] = int(ln.split("=")[1])
        elif key.startswith("m0"):
            r, c = (int(v) for v in re.findall(r"\d+", key)[1:3])
            cur[(r, c)] = _embs_real(ln.split("=")[1])
        elif key.startswith("m1"):
            r, q, c = (int(v) for v in re.findall(r"\d+", key)[1:4])
            cur[(r, q, c)] = _embs_real(ln.split("=")[1])
        elif ln.strip().startswith("end "):
            M0 = np.zeros((dims["nrow"], dims["ncol"]))
            M1 = np.zeros((dims["nrow"], dims["ncol"], max(dims["nq"], 1)))
            for idx, v in cur.items():
                if len(idx) == 2:
                    M0[idx[0] - 1, idx[1] - 1] = v
                else:
                    M1[idx[0] - 1, idx[2] - 1, idx[1] - 1] = v
            objs[label] = (dims, M0, M1)
            cur = None
    return nnodes, nmodes, objs


def test_embs_reader_rules_read_flexsids_writer_output(flexsid_sid):
    """flexsid's text read by EMBS_ModelicaLib's rules: the counts of line 1, every m0 and m1 entry
    (m1 as row, mode, col) to 1e-15 relative (the C reader computes base * 10^exp, not the nearest
    double). Where EMBS's rules and the standard part: EMBS ignores the structure code, so the unit
    blocks (structure 4: AP here) come out zero, and a symmetric block (structure 2: Me here, the unit
    matrix to 2e-16) comes out as its lower triangle; EMBS sets Me = I itself but reads AP.M0."""
    text = to_sid_fem(flexsid_sid)
    nnodes, nmodes, objs = _embs_read(text)
    assert (nnodes, nmodes) == (11, 3)
    mine = _objects(flexsid_sid)
    J6 = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    for name, (dims, M0, M1) in objs.items():
        t = mine[name]
        ref0, ref1 = t.M0, t.M1
        if name == "J":
            ref0 = np.array([[t.M0[a, b]] for a, b in J6])
            ref1 = np.stack([t.M1[a, b, :] for a, b in J6])[:, None, :]
        if dims["structure"] == 4:
            assert not np.any(M0) and np.array_equal(ref0, np.eye(*ref0.shape)), name  # EMBS: zero
            continue
        if dims["structure"] == 2:  # EMBS: the lower triangle only (flexsid's Me: I + 1e-16 off the diagonal)
            ref0 = np.tril(ref0)
        np.testing.assert_allclose(M0, ref0, rtol=1e-15, atol=0, err_msg=name)
        if ref1 is not None:
            np.testing.assert_allclose(M1, ref1, rtol=1e-15, atol=0, err_msg=name)
    assert set(objs) == set(mine)
    assert len(text.splitlines()[0]) < 511  # EMBS reads lines into a 512-byte buffer
    assert max(len(ln) for ln in text.splitlines()) < 511


@pytest.mark.parametrize("old,new,fragment", [
    ("ielastq(3) =", "ielastq(9) =", "refmod.ielastq: name 9 is given, but nelastq = 3"),
    ("ksigma\n    order        = 0\n    nrow         = 3\n    ncol         = 1\n    nq           = 3\n"
     "    nqn          = 0\n    structure    = 0\n    m0( 1, 1)    = 0.000000",
     "ksigma\n    order        = 0\n    nrow         = 3\n    ncol         = 1\n    nq           = 3\n"
     "    nqn          = 0\n    structure    = 0\n    m0( 1, 1)    = 1.000000",
     "ksigma: structure 0 (zero) has no nonzero m0 entries, got 1"),
    ("    m1( 1, 2, 1)    = -3.412949", "    m1( 1, 2, 1)    = -3.5", "J: 3 x 3 must be symmetric"),
    ("new frame\n", "new frame\nnew node = 1\nend node\n", "frame/1: lacks origin"),
])
def test_broken_welib_text_is_refused_in_one_line(tmp_path, old, new, fragment):
    """The welib layout is read with the same checks as the SIMPACK one: one line naming the file,
    the line and the field."""
    text = WELIB.read_text()
    assert text.count(old) == 1
    p = tmp_path / "bad.SID_FEM"
    p.write_text(text.replace(old, new))
    with pytest.raises(InputError) as e:
        read_sid_fem(p)
    msg = str(e.value)
    assert msg.startswith("bad.SID_FEM: SID_FEM line ") and fragment in msg and "\n" not in msg


def test_fembeam_layout_first_line(welib_text, tmp_path):
    """FEMBeam's write_sid.m (github jgeisler0303/FEMBeam, GPL-3, MATLAB; welib's sid.py follows it)
    writes the layout of welib's text after one comment line '<n> nodes, <m> modes, generated by
    FEMBeam2SID ...' (FEMBeam2SID.m). Not run here (no MATLAB or Octave): the welib text under such
    a line, built in this test, reads as the welib text, the counts checked against the line."""
    line = "11 nodes, 3 modes, generated by FEMBeam2SID MATLAB script on 01-Jan-2024 by test\n"
    p = tmp_path / "fembeam.SID_FEM"
    p.write_text(line + WELIB.read_text())
    sid = read_sid_fem(p)
    assert sid.provenance["sid_fem_m1_order"] == M1_ROW_COL_MODE and sid.provenance["sid_fem_comment"] == line.strip()
    for name, t in _objects(welib_text).items():
        u = _objects(sid)[name]
        assert np.array_equal(t.M0, u.M0) and (t.M1 is None or np.array_equal(t.M1, u.M1)), name
    p.write_text(line.replace("11 nodes", "12 nodes") + WELIB.read_text())
    with pytest.raises(InputError, match="the header says 12 nodes, the frame has 11"):
        read_sid_fem(p)
