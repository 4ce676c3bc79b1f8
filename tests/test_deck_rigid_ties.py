"""Rigid and averaging elements of decks (Nastran RBE2 / RBE3, CalculiX *RIGID BODY, Abaqus
*KINEMATIC COUPLING and *COUPLING) as named nodes on their masters; frame decks' grids as named nodes.

Independent values: the same ties written natively in a model file (the tie machinery of
preprocess/interface3d.py on the same sets); CalculiX 2.20's own *STATIC solution of the
*RIGID BODY deck (tests/data/rigid_ties/bar_rigid.dat, rerun where ccx is installed); the weighted
least-squares rigid fit computed here with numpy for the RBE3 weights. Fixtures:
tests/data/rigid_ties (make_decks.py there).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest

from flexsid.cli import main
from flexsid.errors import InputError
from flexsid.sid import skew
from preprocess.loads import node_force, node_torque
from preprocess.model_file import load_model
from preprocess.statics import StaticSolver
from preprocess.supports import make_support
from reducer.reduce import reduce

DATA = Path(__file__).resolve().parent / "data" / "rigid_ties"
NASTRAN = Path(__file__).resolve().parent / "data" / "nastran"
ROOT_MASTER, TIP_MASTER = (-0.05, 0.03, 0.02), (0.56, 0.035, 0.025)  # make_decks.py
LOADS = {"fy": 100.0, "fz": -50.0, "mx": 20.0}  # make_decks.py: N, N, N m at the tip master

MODESET = Path(__file__).parent / "data" / "buckens_interfaces_raw.toml"  # 6 free + unit loads at every node


def model_file(tmp_path, deck: str, nodes: str = "", name: str = "m") -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(f'[model]\nname = "{name}"\nfamily = "mesh"\n[mesh]\nfile = "{deck}"\n' + (f"[nodes]\n{nodes}" if nodes else ""))
    return p


def test_rbe2_masters_are_named_nodes_without_mesh_dofs():
    """Two RBE2 spiders: named nodes at the GRIDs of GN (the model file names one, the other is a
    node by itself); the masters belong to no element and add no free DOF: 132 points x 3 + 2 x 6,
    and the constrained free K has exactly the 6 rigid motions."""
    m = load_model(str(DATA / "bar_rbe2.toml"))
    assert list(m.named_nodes) == ["root", "RBE2_102"]
    assert m.ndof == 132 * 3 + 12
    assert np.allclose(m.named_nodes["root"].position, ROOT_MASTER, atol=0, rtol=1e-15)
    assert np.allclose(m.named_nodes["RBE2_102"].position, TIP_MASTER, atol=0, rtol=1e-15)
    assert {t["name"]: (t["tie"], t["dependents"], t["master_grid"]) for t in m.meta["deck_ties"]} == {
        "RBE2_101": ("rigid", 12, 9001), "RBE2_102": ("rigid", 12, 9002)}
    G = m.constraints.toarray()
    N = np.linalg.svd(G)[2][np.linalg.matrix_rank(G):].T  # null space of the ties
    lam = np.linalg.eigvalsh(N.T @ m.K.toarray() @ N)
    assert (np.abs(lam) < 1e-8 * lam.max()).sum() == 6


def test_rbe2_deck_equals_the_same_ties_written_natively(tmp_path):
    """K, M and the tie rows of the RBE2 deck equal those of the model file that ties named nodes at
    the same positions rigidly to SET1 sets of the same grids, exactly; and the SIDs' node phi and psi
    at the masters (eigenmodes and static modes at both interfaces) to 1e-10 (measured 0)."""
    a = load_model(str(DATA / "bar_rbe2.toml"))
    b = load_model(str(DATA / "bar_native.toml"))
    for x, y in ((a.K, b.K), (a.M, b.M), (a.constraints, b.constraints)):
        assert abs(x - y).max() == 0
    ms = MODESET
    sa, sb = reduce(a, ms, fields=False), reduce(b, ms, fields=False)
    assert sa.mode_names == sb.mode_names and sum(n.startswith("static") for n in sa.mode_names) == 12
    for label in ("root", "RBE2_102"):
        for q in ("phi", "psi"):
            x, y = getattr(sa.frames[label], q).M0, getattr(sb.frames[label], q).M0
            assert np.abs(x - y).max() <= 1e-10 * np.abs(y).max()


def _parse_dat(text: str) -> dict[int, np.ndarray]:
    out = {}
    for line in text.splitlines():
        t = line.split()
        if len(t) == 4 and re.fullmatch(r"\d+", t[0]):
            out[int(t[0])] = np.array([float(v) for v in t[1:]])
    return out


def _flexsid_tip(model) -> np.ndarray:
    """(U, Theta) of the tip master under the deck's loads, the root face clamped [m, rad]."""
    F = (node_force(model, "RIGID_9002", "y", LOADS["fy"]) + node_force(model, "RIGID_9002", "z", LOADS["fz"])
         + node_torque(model, "RIGID_9002", LOADS["mx"], axis="x"))
    u = StaticSolver(model, make_support(model, "cantilever", root="root")).solve(F)
    return u[model.named_nodes["RIGID_9002"].dofs]


def test_calculix_rigid_body_against_ccx_static():
    """bar_rigid.inp: *RIGID BODY, NSET=TIP, REF NODE=9002, ROT NODE=9003, ROOT held, forces at 9002
    and a moment at 9003 (CalculiX: the ROT NODE's DOFs are the body's rotations). flexsid's static
    deflection of the same deck (the rigid body its named node RIGID_9002, ROOT clamped by a rigid
    tie held) against CalculiX 2.20's: translations and rotations to 1e-6 of the largest (7 printed
    digits: 5e-7)."""
    model = load_model(str(DATA / "bar_rigid.toml"))
    assert set(model.named_nodes) == {"root", "RIGID_9002"} and model.ndof == 132 * 3 + 12
    ccx = _parse_dat((DATA / "bar_rigid.dat").read_text())
    ref = np.concatenate([ccx[9002], ccx[9003]])
    got = _flexsid_tip(model)
    assert np.abs(got - ref).max() < 1e-6 * np.abs(ref).max(), (got, ref)


@pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) is not installed")
def test_ccx_rerun_reproduces_the_shipped_dat(tmp_path):
    shutil.copy(DATA / "bar_rigid.inp", tmp_path / "bar_rigid.inp")
    subprocess.run([shutil.which("ccx"), "-i", "bar_rigid"], cwd=tmp_path, check=True, capture_output=True,
                   timeout=120)
    new, old = (_parse_dat(p.read_text()) for p in (tmp_path / "bar_rigid.dat", DATA / "bar_rigid.dat"))
    scale = max(np.abs(v).max() for v in old.values())
    assert new.keys() == old.keys() and max(np.abs(new[k] - old[k]).max() for k in old) < 1e-6 * scale


def test_abaqus_couplings_equal_native_ties(tmp_path):
    """bar_coupling.inp: *KINEMATIC COUPLING at 9001 on ROOT (rigid) and *COUPLING on the element
    surface of the tip bricks' faces S4 with *DISTRIBUTING (averaging, face-area weights): the tie
    rows equal those of named nodes written natively on the Nastran twin's SET1 sets, exactly."""
    a = load_model(str(model_file(tmp_path, str(DATA / "bar_coupling.inp"), name="a")))
    assert list(a.named_nodes) == ["KINEMATIC_9001", "TIPDIST"]
    assert [a.fe.ties[k].kind for k in a.named_nodes] == ["rigid", "averaging"]
    nodes = (f'KINEMATIC_9001 = {{ set = "SET1_101", interface = "rigid", xyz = {list(ROOT_MASTER)} }}\n'
             f'TIPDIST = {{ set = "SET1_102", interface = "averaging", xyz = {list(TIP_MASTER)} }}\n')
    b = load_model(str(model_file(tmp_path, str(DATA / "bar_sets.bdf"), nodes, name="b")))
    for x, y in ((a.K, b.K), (a.constraints, b.constraints)):
        assert abs(x - y).max() <= 1e-12 * abs(y).max()


def test_rbe3_weights_are_the_weighted_least_squares_fit():
    """RBE3 201 (REFGRID 9002, WT 1.0 on the tip's corner grids, 2.0 on the others): the master's
    motion is the weighted least-squares rigid fit of the grids' displacements (computed here by
    numpy lstsq with sqrt(w) rows), for a random displacement, to 1e-12; a pure force at the master
    is carried by grid forces in equilibrium (force and moment about the master)."""
    m = load_model(str(DATA / "bar_rbe3.toml"))
    tie = m.fe.ties["RBE3_201"]
    assert tie.kind == "averaging"
    y, z = tie.xyz[:, 1], tie.xyz[:, 2]
    corner = (np.isclose(y, 0) | np.isclose(y, 0.06)) & (np.isclose(z, 0) | np.isclose(z, 0.04))
    w = np.where(corner, 1.0, 2.0)
    assert np.allclose(tie.weights, w / w.sum(), rtol=1e-14, atol=0)
    rng = np.random.default_rng(3)
    u = rng.standard_normal((tie.nodes.size, 3))
    r = tie.xyz - TIP_MASTER
    T = np.concatenate([np.broadcast_to(np.eye(3), (r.shape[0], 3, 3)), -skew(r)], axis=2).reshape(-1, 6)
    sw = np.repeat(np.sqrt(w), 3)
    fit = np.linalg.lstsq(sw[:, None] * T, sw * u.ravel(), rcond=None)[0]
    G = m.constraints.tocsr()
    master = m.named_nodes["RBE3_201"].dofs
    rows = np.unique(G[:, master].nonzero()[0])
    x = np.zeros(m.ndof)
    x[(3 * tie.nodes[:, None] + np.arange(3)).ravel()] = u.ravel()
    Gs = G[rows]
    # G x = 0 with the point DOFs set: master = -(G_master)^-1 G_points x
    Gm = Gs[:, master].toarray()
    got = -np.linalg.solve(Gm, Gs @ x)
    assert np.abs(got - fit).max() < 1e-12 * np.abs(fit).max()
    # a unit force F at the master: point forces f = C^T F, in equilibrium with F about the master
    C = -np.linalg.solve(Gm, Gs.toarray())
    F = np.array([0.0, 1.0, -2.0, 0.0, 0.0, 0.0])
    f = (C.T @ F)[(3 * tie.nodes[:, None] + np.arange(3)).ravel()].reshape(-1, 3)
    assert np.allclose(f.sum(axis=0), F[:3], atol=1e-12) and np.allclose(np.cross(r, f).sum(axis=0), 0, atol=1e-12)


def test_import_lists_the_ties_with_their_kind(tmp_path, capsys):
    """flexsid import of the RBE2 deck names one node per RBE2 on its set, interface rigid; the file
    loads back with the masters at the GN grids and no extra mesh DOF."""
    out = tmp_path / "bar.toml"
    assert main(["import", str(DATA / "bar_rbe2.bdf"), "-o", str(out)]) == 0
    doc = tomllib.loads(out.read_text())
    assert doc["nodes"] == {"rbe2_101": {"set": "RBE2_101", "interface": "rigid"},
                            "rbe2_102": {"set": "RBE2_102", "interface": "rigid"}}
    m = load_model(str(out))
    assert list(m.named_nodes) == ["rbe2_101", "rbe2_102"] and m.ndof == 132 * 3 + 12
    assert np.allclose(m.named_nodes["rbe2_102"].position, TIP_MASTER, rtol=1e-15)
    out2 = tmp_path / "coup.toml"
    assert main(["import", str(DATA / "bar_coupling.inp"), "-o", str(out2)]) == 0
    nodes = tomllib.loads(out2.read_text())["nodes"]
    assert nodes["kinematic_9001"] == {"set": "KINEMATIC_9001", "interface": "rigid"}
    assert nodes["tipdist"] == {"set": "TIPDIST", "interface": "averaging"}
    assert {"root", "tip"} <= set(nodes)  # the deck's own node sets, as before


def test_frame_nodes_by_grid_id(tmp_path):
    """A CBEAM deck's named node { set = "GRID_6" } is grid 6 with its own six DOFs: the model equals
    the one naming SET1 11 (which holds grid 6) exactly; no tie, no extra DOF."""
    a = load_model(str(model_file(tmp_path, str(NASTRAN / "frame_pbeam.bdf"), 'T2 = { set = "GRID_6" }\n', "a")))
    b = load_model(str(model_file(tmp_path, str(NASTRAN / "frame_pbeam.bdf"), 'T2 = { set = "SET1_11" }\n', "b")))
    assert a.family == "frame3d" and abs(a.K - b.K).max() == 0 and abs(a.M - b.M).max() == 0
    assert np.array_equal(a.named_nodes["T2"].dofs, b.named_nodes["T2"].dofs)
    assert a.constraints is None or a.constraints.shape[0] == 0


def test_import_of_a_frame_deck_names_its_set_grids(tmp_path, capsys):
    """flexsid import of the CBEAM deck: every grid of its SPC1 and SET1 sets a named node directly
    (set = "GRID_<id>", no interface); the file loads back, the nodes at those grids."""
    out = tmp_path / "frame.toml"
    assert main(["import", str(NASTRAN / "frame_pbeam.bdf"), "-o", str(out)]) == 0
    doc = tomllib.loads(out.read_text())
    assert doc["nodes"] and all(set(v) == {"set"} and v["set"].startswith("GRID_") for v in doc["nodes"].values())
    m = load_model(str(out))
    assert m.family == "frame3d" and set(m.named_nodes) == set(doc["nodes"])
    pts = {int(g): p for g, p in zip(m.fe.grid_ids, m.fe.nodes if hasattr(m.fe, "nodes") else m.mesh_points)}
    for label, v in doc["nodes"].items():
        g = int(v["set"].split("_")[1])
        assert np.allclose(m.named_nodes[label].position, pts[g])


BASE = (DATA / "bar_rbe2.bdf").read_text()
RBE2_TIP = [ln for ln in BASE.splitlines() if ln.startswith("RBE2    102")][0]
ERRORS = [
    ("RBE2    101     9001    123456  1       THRU    12", "RBE2    101     9001    12      1       THRU    12",
     "CM = 12"),
    ("RBE2    101     9001    123456  1       THRU    12", "RBE2    101     9009    123456  1       THRU    12",
     "master grid 9009 is no GRID"),
    ("RBE2    101     9001    123456  1       THRU    12", "RBE2    101     9002    123456  1       THRU    12",
     "already the master of RBE2 101"),
    ("RBE2    101     9001    123456  1       THRU    12", "RBE2    101     9001    123456  1       THRU    12      9001",
     "GN 9001 among them"),
    ("RBE2    101     9001    123456  1       THRU    12", "RBE2    101     9001    123456  1       THRU    12      9002",
     "dependent grid 9002 belongs to no solid element"),
    ("RBE2    101     9001    123456  1       THRU    12", "RBE3    101             9001    123     1.      123     1",
     "REFC = 123"),
    ("RBE2    101     9001    123456  1       THRU    12", "RBE3    101             9001    123456  1.      123456  1",
     "C = 123456"),
    ("RBE2    101     9001    123456  1       THRU    12", "RBE3    101             9001    123456  123     1",
     "a weight WTi"),
    ("RBE2    101     9001    123456  1       THRU    12", "RBAR    101     9001    1", "RBAR: these rigid elements"),
]


@pytest.mark.parametrize("old,new,msg", ERRORS, ids=[e[2][:30] for e in ERRORS])
def test_nastran_tie_errors_are_one_line(old, new, msg, tmp_path):
    assert old in BASE
    p = tmp_path / "bad.bdf"
    p.write_text(BASE.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        load_model(str(model_file(tmp_path, str(p))))
    text = str(exc.value)
    assert msg in text and "\n" not in text and "bad.bdf" in text, text


def test_rbe2_in_a_bar_deck_is_refused(tmp_path):
    text = (NASTRAN / "frame_pbeam.bdf").read_text().replace("ENDDATA", "RBE2,900,1,123456,2,3\nENDDATA")
    p = tmp_path / "bad.bdf"
    p.write_text(text)
    with pytest.raises(InputError, match="in a deck of bars"):
        load_model(str(model_file(tmp_path, str(p))))


ABQ = (DATA / "bar_coupling.inp").read_text()
ABQ_ERRORS = [
    ("*DISTRIBUTING\n", "*DISTRIBUTING, WEIGHTING METHOD=LINEAR\n", "only UNIFORM"),
    ("*DISTRIBUTING\n1, 6", "*STEP\n*STATIC\n*END STEP", "needs *KINEMATIC or *DISTRIBUTING"),
    ("ROOT, 1, 3", "ROOT, 4, 6", "DOFs 4 to 6"),
    ("SURFACE=TIPFACE,", "SURFACE=NOPE,", "no *SURFACE of that name"),
    ("TIPCELLS, S4", "TIPCELLS, S9", "faces S1 to S6"),
    ("*KINEMATIC COUPLING, REF NODE=9001", "*KINEMATIC COUPLING, REF NODE=9999", "REF NODE 9999 is no *NODE"),
    ("*KINEMATIC COUPLING, REF NODE=9001\nROOT, 1, 3", "*RIGID BODY, REF NODE=9001", "needs NSET=, ELSET="),
    ("*KINEMATIC COUPLING, REF NODE=9001\nROOT, 1, 3", "*RIGID BODY, NSET=ROOT, REF NODE=9002",
     "already the master of"),
]


@pytest.mark.parametrize("old,new,msg", ABQ_ERRORS, ids=[e[2][:30] for e in ABQ_ERRORS])
def test_abaqus_tie_errors_are_one_line(old, new, msg, tmp_path):
    assert old in ABQ
    p = tmp_path / "bad.inp"
    p.write_text(ABQ.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        load_model(str(model_file(tmp_path, str(p))))
    text = str(exc.value)
    assert msg in text and "\n" not in text and "bad.inp" in text, text
