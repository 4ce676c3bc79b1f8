"""The Exudyn export (flexsid/sid_exudyn.py) and loader (flexsid/exudyn_body.py).

Fixtures (tests/data/exudyn/): an aluminium bar 1 m x 20 mm x 20 mm, 10 hexahedron20 bricks, both
end faces tied by averaging ties (the mesh's own M, K are the model's); the mode sets free_eigen
(8 free-free eigenmodes) and tangent_pin (cantilever modes + tip forces at the pivot, which move
the mass centre, so that every coupling integral is nonzero); the flexsid system of the pendulum.
"""

from __future__ import annotations

import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from flexsid.cli import main

DATA = Path(__file__).parent / "data" / "exudyn"
MODEL = DATA / "bar_hex20.toml"


def _reduce(modeset: str):
    from preprocess.model_file import load_model
    from reducer.reduce import reduce

    model = load_model(str(MODEL))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return model, reduce(model, str(DATA / f"{modeset}.toml"))


@pytest.fixture(scope="module")
def tangent(tmp_path_factory):
    """(model, SID, exported .npz with the model's matrices, SID file) of the tangent_pin set."""
    from flexsid.sid import write
    from flexsid.sid_exudyn import write_exudyn_model

    model, sid = _reduce("tangent_pin")
    folder = tmp_path_factory.mktemp("exudyn")
    npz = write_exudyn_model(sid, model, folder / "bar.npz")
    h5 = write(sid, folder / "bar.sid.h5", "hdf5")
    return model, sid, npz, h5


def _fem(data):
    """Exudyn's FEMinterface filled from the file's full matrices (nothing of flexsid)."""
    import scipy.sparse as sp
    from exudyn.FEM import FEMinterface

    def csr(name):
        return sp.csr_matrix((data[f"{name}_data"], data[f"{name}_indices"], data[f"{name}_indptr"]),
                             shape=tuple(data[f"{name}_shape"]))

    fem = FEMinterface()
    fem.nodes = {"Position": data["full_node_positions"]}
    fem.massMatrix, fem.stiffnessMatrix = csr("full_mass"), csr("full_stiffness")
    fem.modeBasis = {"matrix": data["full_mode_basis"], "type": "flexsid"}
    return fem


def test_file_is_plain_npz(tangent):
    """No pickles, no object arrays: every member loads with allow_pickle=False and is numeric or a
    fixed-width string."""
    _, sid, npz, _ = tangent
    with zipfile.ZipFile(npz) as z:
        assert all(n.endswith(".npy") for n in z.namelist())
    with np.load(npz, allow_pickle=False) as d:
        kinds = {k: d[k].dtype.kind for k in d.files}
    assert set(kinds.values()) <= {"f", "i", "U"}, kinds
    from flexsid.sid_exudyn import load_arrays

    d = load_arrays(npz)
    n_mesh = int(d["mesh_node_count"])
    assert n_mesh == 128 and d["modeBasis"].shape == (3 * (128 + 2), sid.nq)
    assert [str(s) for s in d["interface_labels"]] == ["pin", "tip"]
    # the interface nodes are the extra nodes after the mesh, with the SID's node positions and phi
    for lb, i in zip(d["interface_labels"], d["interface_nodes"]):
        node = sid.frames[str(lb)]
        assert np.array_equal(d["referencePositions"][3 * i:3 * i + 3], node.origin.M0[:, 0])
        assert np.array_equal(d["modeBasis"][3 * i:3 * i + 3], node.phi.M0)
    assert d["triangleMesh"].shape == (2 * (4 * 10 + 2), 3)  # 42 boundary quads of the bar, 2 triangles each
    assert d["triangleMesh"].max() < n_mesh


def test_invariants_from_sid_equal_exudyns_interface(tangent):
    """Every ObjectFFRFreducedOrder invariant from the SID alone (A, Gr, Ct0, J0, mdCM0, Me, Ke) equals
    Exudyn's own ObjectFFRFreducedOrderInterface computed from the full M, K and mode basis of the same
    model, relative 1e-10 of each matrix's largest entry (measured <= 3e-15, Ke 9e-13: Exudyn rounds
    entries below 1e-13 of the largest to zero)."""
    pytest.importorskip("exudyn")
    from exudyn.FEM import ObjectFFRFreducedOrderInterface

    from flexsid.sid_exudyn import INVARIANT_KEYS, invariants, load_arrays

    _, sid, npz, _ = tangent
    cms = ObjectFFRFreducedOrderInterface(_fem(load_arrays(npz)))
    exu = {"mass": cms.totalMass, "inertia": cms.inertiaLocal, "centerOfMass": cms.chiU,
           "centerOfMassTilde": cms.chiUtilde, "mPsiTildePsi": cms.mPsiTildePsi,
           "mPsiTildePsiTilde": cms.mPsiTildePsiTilde, "mPhitTPsi": cms.mPhitTPsi,
           "mPhitTPsiTilde": cms.mPhitTPsiTilde, "mXRefTildePsi": cms.mXRefTildePsi,
           "mXRefTildePsiTilde": cms.mXRefTildePsiTilde, "massMatrixReduced": cms.massMatrixReduced,
           "stiffnessMatrixReduced": cms.stiffnessMatrixReduced}
    ours = invariants(sid)
    for key in INVARIANT_KEYS:
        b = np.asarray(exu[key], dtype=float)
        assert np.abs(b).max() > 0, key  # a coupling that vanishes would test nothing
        err = np.abs(np.asarray(ours[key]) - b).max() / np.abs(b).max()
        assert err < 1e-10, (key, err)


def test_exudyn_eigenmodes_equal_sid_frequencies(tmp_path):
    """Exudyn's FEMinterface.ComputeEigenmodes (its dense path) of the exported full M and K gives
    the SID's free-free frequencies to 1e-8 (measured 2e-10): the mode set is
    pure free eigenmodes, and the averaging ties leave the mesh's matrices those of the model."""
    pytest.importorskip("exudyn")
    from flexsid.sid_exudyn import load_arrays, write_exudyn_model

    model, sid = _reduce("free_eigen")
    fem = _fem(load_arrays(write_exudyn_model(sid, model, tmp_path / "free.npz")))
    fem.ComputeEigenmodes(sid.nq, excludeRigidBodyModes=6, useSparseSolver=False)
    # the dense path keeps every eigenvalue (rigid ones first) and trims only the mode basis
    f_exu = np.sqrt(np.asarray(fem.eigenValues)[6:6 + sid.nq]) / (2 * np.pi)
    assert f_exu == pytest.approx(sid.frequencies_hz, rel=1e-8)
    # Exudyn's sparse path (ARPACK, its own tolerance) is looser: 5e-10 with numpy 1.26, 4e-8 with
    # numpy 2.4 on this bar, where scipy's dense eigh of the same matrices agrees with the SID to 3e-10
    fem.ComputeEigenmodes(sid.nq, excludeRigidBodyModes=6, useSparseSolver=True)
    f_sparse = np.sqrt(np.asarray(fem.eigenValues)) / (2 * np.pi)
    assert f_sparse == pytest.approx(sid.frequencies_hz, rel=1e-6)


def test_export_check_from_model_and_sid(tangent, tmp_path, capsys):
    """flexsid export MODEL --modeset ... and export SID ... --format exudyn --check both pass; the
    readback carries the node shapes of both interface nodes and the inertia group A exactly."""
    _, sid, _, h5 = tangent
    out = tmp_path / "m.npz"
    assert main(["export", str(MODEL), "--modeset", str(DATA / "tangent_pin.toml"), "--format", "exudyn",
                 "-o", str(out), "--check"]) == 0
    text = capsys.readouterr().out
    assert "check passed" in text and "inertia_second_order" in text
    assert main(["export", str(h5), "--format", "exudyn", "-o", str(tmp_path / "s.npz"), "--check"]) == 0
    from flexsid.sid_exudyn import read_exudyn

    back = read_exudyn(tmp_path / "s.npz")
    A0, A1 = sid.groups["inertia"]["A"], back.groups["inertia"]["A"]
    assert np.abs(A0 - A1).max() <= 1e-14 * np.abs(A0).max()
    assert "full_mass_data" not in np.load(tmp_path / "s.npz").files  # a SID has no FE matrices


def test_frame_model_refused_in_one_line(tmp_path, capsys):
    """A space frame's nodes have rotational DOFs, which ObjectFFRFreducedOrder cannot carry."""
    code = main(["export", "blade3d", "--modeset", "blade3d_tangent", "--format", "exudyn",
                 "-o", str(tmp_path / "b.npz")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "rotational DOFs" in err[0]
    assert not (tmp_path / "b.npz").exists()


def test_sid_without_inertia_group_refused(tangent, tmp_path, capsys):
    """SID_FEM text has no side groups: the export names the missing group and says to reduce again."""
    _, _, _, h5 = tangent
    text = tmp_path / "bar.SID_FEM"
    assert main(["export", str(h5), "--format", "sid_fem", "-o", str(text)]) == 0
    capsys.readouterr()
    assert main(["export", str(text), "--format", "exudyn", "-o", str(tmp_path / "t.npz")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "inertia" in err[0] and "reduce" in err[0]


# ------------------------------------------------------------------------------------------
# the same flexible pendulum in flexsid's mbs and in Exudyn
# ------------------------------------------------------------------------------------------

def exudyn_pendulum(path, t_end: float, h: float, rho: float, g=(0.0, 0.0, -9.81)):
    """The bar of ``path`` pinned at "pin" (spherical joint to ground), released from rest along x:
    Exudyn's generalized-alpha at the fixed step h [s]. Returns (t, tip (n, 3) [m], energy [J])."""
    import exudyn as exu
    import exudyn.itemInterface as eii

    from flexsid.exudyn_body import add_exudyn_body

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    b = add_exudyn_body(mbs, path, gravity=g)
    ground = mbs.AddObject(eii.ObjectGround())
    mg = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    mbs.AddObject(eii.ObjectJointSpherical(markerNumbers=[mg, b.markers["pin"]]))
    OV = exu.OutputVariableType
    tip = mbs.AddSensor(eii.SensorMarker(markerNumber=b.markers["tip"], outputVariableType=OV.Position,
                                         storeInternal=True))
    rigid = {k: mbs.AddSensor(eii.SensorNode(nodeNumber=b.node_rigid, outputVariableType=v, storeInternal=True))
             for k, v in (("r", OV.Position), ("v", OV.Velocity), ("A", OV.RotationMatrix),
                          ("w", OV.AngularVelocityLocal))}
    modal = {k: mbs.AddSensor(eii.SensorNode(nodeNumber=b.node_modal, outputVariableType=v, storeInternal=True))
             for k, v in (("q", OV.Coordinates), ("qd", OV.Coordinates_t))}
    mbs.Assemble()
    st = exu.SimulationSettings()
    st.timeIntegration.endTime = t_end
    st.timeIntegration.numberOfSteps = int(round(t_end / h))
    st.timeIntegration.generalizedAlpha.spectralRadius = rho
    st.timeIntegration.verboseMode = 0
    st.timeIntegration.newton.relativeTolerance = 1e-10
    st.timeIntegration.newton.absoluteTolerance = 1e-12
    st.solution.file.write = False
    st.solution.sensors.writePeriod = h
    mbs.SolveDynamic(st)
    states = {k: mbs.GetSensorStoredData(i)[:, 1:] for k, i in {**rigid, **modal}.items()}
    data = mbs.GetSensorStoredData(tip)
    return data[:, 0], data[:, 1:], exudyn_energy(b.data, states, np.asarray(g, dtype=float)), states, b.data


def exudyn_energy(d: dict, s: dict, g: np.ndarray) -> np.ndarray:
    """Exudyn's own energy [J] along the run: 1/2 u^T M(q) u with its mass matrix (the blocks of
    exudyn.FEM.ObjectFFRFreducedOrderInterface.UFmassFFRFreducedOrder, written for v, omega in body
    axes, qdot) + 1/2 q^T Ke q - g . (m r + A (m chi + mPhitTPsi q))."""
    m = float(d["mass"])
    out = []
    for r, v, Af, w, q, qd in zip(s["r"], s["v"], s["A"], s["w"], s["q"], s["qd"]):
        A = Af.reshape(3, 3)
        Z = np.kron(q, np.eye(3)).T
        Mtr = -A @ (m * d["centerOfMassTilde"] + d["mPhitTPsiTilde"] @ Z)
        Mrf = -(d["mXRefTildePsi"] + Z.T @ d["mPsiTildePsi"])
        X = d["mXRefTildePsiTilde"] @ Z
        Mrr = d["inertia"] + X + X.T + Z.T @ d["mPsiTildePsiTilde"] @ Z
        T = (0.5 * (m * v @ v + w @ Mrr @ w + qd @ d["massMatrixReduced"] @ qd) + v @ Mtr @ w
             + v @ (A @ d["mPhitTPsi"]) @ qd + w @ Mrf @ qd)
        U = 0.5 * q @ d["stiffnessMatrixReduced"] @ q - g @ (m * r + A @ (m * d["centerOfMass"] + d["mPhitTPsi"] @ q))
        out.append(T + U)
    return np.array(out)


def flexsid_pendulum(h5, t_end: float, h: float, rho: float, stiffening: bool = False):
    """The same pendulum in flexsid's mbs (tests/data/exudyn/mbs_bar_pendulum.toml)."""
    from mbs.runner import run_analyses
    from mbs.system_file import load_system_file

    doc = load_system_file(DATA / "mbs_bar_pendulum.toml", {"sid": str(h5), "t_end": t_end, "step": h, "rho": rho},
                           stiffening=stiffening)
    ts = run_analyses(doc, progress=False).analyses["swing"].record["time_series"]
    c = ts["columns"]
    return np.asarray(ts["t"]), np.column_stack([c["tip.x"], c["tip.y"], c["tip.z"]]), np.asarray(c["energy.total"])


def compare_pendulum(tangent, t_end: float, h: float = 1e-3, rho: float = 0.9) -> dict:
    _, _, npz, h5 = tangent
    te, tip_e, E_e, states, d = exudyn_pendulum(npz, t_end, h, rho)
    tf, tip_f, E_f = flexsid_pendulum(h5, t_end, h, rho)
    assert np.allclose(te, tf, atol=1e-12)
    g = np.array([0.0, 0.0, -9.81])
    # the gravity torque Exudyn leaves out: (mPhitTPsi q) x A^T g, the shift of the mass centre by q
    left = [np.linalg.norm(np.cross(d["mPhitTPsi"] @ q, A.reshape(3, 3).T @ g)) for q, A in zip(states["q"], states["A"])]
    kept = [np.linalg.norm(np.cross(float(d["mass"]) * d["centerOfMass"], A.reshape(3, 3).T @ g)) for A in states["A"]]
    return {"tip": float(np.linalg.norm(tip_f - tip_e, axis=1).max()),
            "drift_flexsid": float(np.ptp(E_f)), "drift_exudyn": float(np.ptp(E_e)),
            "torque_left_out": float(max(left)), "torque_kept": float(max(kept))}


def test_pendulum_flexsid_and_exudyn_agree_short(tangent):
    """0.1 s of the swing (100 steps of 1 ms, spectral radius 0.9 in both codes), stiffening off in
    flexsid (Exudyn's object has none): the tip positions agree to 1e-5 m (measured 1.0e-7 m) and each
    code's energy stays within 1e-4 J of its start (of m g L / 2 = 5.3 J; measured 1.5e-7 J flexsid,
    1.5e-6 J Exudyn)."""
    pytest.importorskip("exudyn")
    r = compare_pendulum(tangent, 0.1)
    assert r["tip"] < 1e-5, r
    assert r["drift_flexsid"] < 1e-4 and r["drift_exudyn"] < 1e-4, r


@pytest.mark.slow
def test_pendulum_flexsid_and_exudyn_agree_one_second(tangent):
    """1 s (the bar swings through the bottom to the other side): tip trajectories within 1 mm
    (measured 4.4e-5 m). Energy drift measured 7e-6 J (flexsid) and 2.8e-4 J (Exudyn), of 5.3 J: Exudyn's
    gravity (LoadMassProportional on MarkerBodyMass) acts with the undeformed centre of mass in the
    torque, which leaves out (mPhitTPsi q) x g (measured up to the value asserted below) and makes its
    gravity non-conservative."""
    pytest.importorskip("exudyn")
    r = compare_pendulum(tangent, 1.0)
    print(r)
    assert r["tip"] < 1e-3, r
    assert r["drift_flexsid"] < 1e-3 and r["drift_exudyn"] < 1e-2, r
    assert 0 < r["torque_left_out"] < 1e-2 * r["torque_kept"], r
