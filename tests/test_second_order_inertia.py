"""Second-order inertia: J(q) and Gr(q) with their parts of second order in q, from the SID's side
group ``inertia`` (A[a, b, k, l] = int Phi_k,a Phi_l,b dm) and the geometric part of Oe.M1.

- J0 + J1 q + J2(q) is the inertia tensor of the deformed body, computed here independently from
  the FE mass matrix and the displaced node positions (Sr(q)^T M Sr(q) with the rotation fields
  about the moved nodes): exact for any q, so equal to round-off;
- the mass part of Oe.M1 (the modal equations' centrifugal term) is d/dq of 1/2 w^T J2 w: the
  identity that makes the equations conservative, checked on the SID's own numbers;
- the 8-mode pendulum without geometric stiffening and without numerical damping (rho_inf = 1):
  with first-order J the modal centrifugal term has no counterpart in the rotational equation and
  the high modes gain energy (measured 9.4e-3 J by 0.6 s; with the position-only Newton test of
  before the run failed near t = 0.57 s); with the second-order terms it keeps its energy (drift
  4.0e-5 J of m g L/2 = 66 J over 0.6 s).
"""

import shutil
from pathlib import Path

import numpy as np
import pytest

from flexsid.sid import OE_PAIRS, write
from mbs.body_flexible import second_order_terms
from preprocess.model_file import load_model
from reducer.reduce import reduce

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def bar():
    model = load_model(DATA / "exudyn" / "bar_hex20.toml")
    return model, reduce(model, DATA / "exudyn" / "tangent_pin.toml")


def test_j_of_q_is_the_inertia_of_the_deformed_body(bar):
    model, sid = bar
    from reducer.basis import build_basis
    from reducer.modeset import load_modeset

    Se = build_basis(model, load_modeset(str(DATA / "exudyn" / "tangent_pin.toml"))).shapes
    o = np.array([float(v) for v in sid.conventions["body_origin"].split(")")[0].strip("(").split(",")])
    J2, _ = second_order_terms(sid.groups["inertia"]["A"])
    rng = np.random.default_rng(3)
    pts = np.asarray(model.points if hasattr(model, "points") else model.mesh_points)[:, :3] - o
    n3 = 3 * pts.shape[0]  # the mesh points' translations come first; the named nodes' DOFs carry no mass
    assert abs(model.M[n3:]).sum() == 0.0
    for scale in (1e-3, 1e-1):
        q = scale * rng.standard_normal(sid.nq)
        x = pts + (Se[:n3] @ q).reshape(-1, 3)  # displaced node positions, body axes
        Sr = np.zeros((model.ndof, 3))
        for a in range(3):
            Sr[:n3, a] = np.cross(np.eye(3)[a], x).ravel()  # rotation field e_a x x(q)
        J_fe = Sr.T @ (model.M @ Sr)
        J_sid = sid.J.M0 + np.einsum("abk,k->ab", sid.J.M1, q) + np.einsum("abkl,k,l->ab", J2, q, q)
        assert np.allclose(J_sid, J_fe, rtol=0, atol=1e-12 * np.abs(J_fe).max()), scale


def test_centrifugal_term_is_the_q_derivative_of_the_second_order_j(bar):
    _, sid = bar
    J2, _ = second_order_terms(sid.groups["inertia"]["A"])
    oe_mass = sid.Oe.M1 - sid.groups["stiffening"]["Oe"]
    rng = np.random.default_rng(5)
    w, q = rng.standard_normal(3), rng.standard_normal(sid.nq)
    Om = np.array([w[a] * w[b] for a, b in OE_PAIRS])
    lhs = -np.einsum("kil,l,i->k", oe_mass, q, Om)                       # the modal equations' term
    rhs = 0.5 * np.einsum("a,abkl,b,l->k", w, J2 + J2.transpose(0, 1, 3, 2), w, q)  # d/dq 1/2 w^T J2 w
    assert np.allclose(lhs, rhs, rtol=0, atol=1e-12 * np.abs(rhs).max())


@pytest.fixture(scope="module")
def swing(tmp_path_factory):
    d = tmp_path_factory.mktemp("swing")
    p8 = DATA / "pendulum8"
    write(reduce(load_model(p8 / "link.toml"), p8 / "clamped8.toml"), d / "link.sid.h5")
    shutil.copy(p8 / "swing.toml", d / "swing.toml")
    return d / "swing.toml"


def _run(path, inertia):
    from mbs.runner import run_analyses
    from mbs.system_file import load_system_file

    doc = load_system_file(path, {})
    doc.inertia = inertia
    rec = run_analyses(doc, progress=False, time_series=True).analyses["fall"].record
    return np.asarray(rec["time_series"]["columns"]["E.total"])


@pytest.mark.slow
def test_pendulum_without_stiffening_keeps_its_energy_with_second_order_inertia(swing):
    E2 = _run(swing, "second_order")
    E1 = _run(swing, "first_order")
    drift2 = E2.max() - E2.min()
    assert drift2 < 2e-4  # J, of m g L/2 = 66 J (measured 4.0e-5)
    assert E1[-1] - E1[0] > 50 * drift2  # first order gains energy (measured 9.4e-3 J by 0.6 s)
