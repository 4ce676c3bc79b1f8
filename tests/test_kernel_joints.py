"""The compiled joints and force elements (mbs/kernel_joints.py, mbs/kernel_forces.py) against the
numpy reference they restate: JointSet.evaluate (g, G, Gf, gdot, gddot), JointSet.g_t and
ForceSet.evaluate, at random states of systems that hold every joint type, every drive and every
force element, on rigid bodies, the ground and a flexible 3D frame (exponential and linear node
frames).

The kernels make the same operations as the reference, summed in another order: they agree to
round-off, measured 5e-16 of each array's largest entry; the bound is 1e-12 (the contract the
compiled integrator codes against).

Time: the first run compiles the kernels, 13 s of CPU on the project's 2-core machine (joints_eval
8 s, forces_eval 4.5 s, measured with an empty NUMBA_CACHE_DIR; this file 18 s wall then); later
runs load them from numba's on-disk cache in about 1 s (this file 6.5 s). The tee SID takes 1.5 s
to reduce.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from mbs_helpers import DATA, fixture_text, sid_file

from mbs import kernel_forces as kf
from mbs import kernel_joints as kj
from mbs.system_file import build_system, load_system_file

TOL = 1e-12
TEE_MODES = """name = "tee_kernels"
frame = "tangent"
root = "root"
[[eigenmodes]]
support = "cantilever"
count = 6
"""
# (file, needs the SID, node_rotation)
SYSTEMS = {
    "every_joint": ("kernel_joints/every_joint.toml", True, None),
    "every_joint_linear": ("kernel_joints/every_joint.toml", True, "linear"),
    "no_joints": ("kernel_joints/no_joints.toml", False, None),
    "spinup": ("mbs_stiffening_spinup.toml", True, None),
    "double": ("mbs_rigid_double.toml", False, None),
    "cylindrical": ("mbs_cylindrical.toml", False, None),
    "axis_springs": ("mbs_axis_springs.toml", False, None),
    "fourbar": ("mbs_system_file_fourbar.toml", False, None),
    "node_load": ("mbs_node_load_arm.toml", False, None),
}
TIMES = (0.3, 1.2, 20.0)  # inside and after the ramps; 20 s wraps the drive rows by many 2 pi


@pytest.fixture(scope="module")
def sid():
    return sid_file(TEE_MODES, model=fixture_text("tee_frame3d.toml"))


def _double_text():
    """mbs_rigid_double.toml with the points its joints name, as tests/test_mbs_rigid.py adds them."""
    text = fixture_text("mbs_rigid_double.toml")
    text = text.replace("angle = 0.3\n", "angle = 0.3\npoints = { tip = [1.0, 0.0, 0.0] }\n", 1)
    return text.replace("end = { position = [0.0, 0.0, 0.0] }",
                        "end = { position = [0.0, 0.0, 0.0] }\ntip = { position = [1.0, 0.0, 0.0] }")


@pytest.fixture(scope="module")
def systems(sid, tmp_path_factory):
    out = {}
    for name, (path, needs_sid, rot) in SYSTEMS.items():
        path = DATA / path
        if name == "double":
            path = tmp_path_factory.mktemp("kernel_joints") / "double.toml"
            path.write_text(_double_text())
        doc = load_system_file(path, {"sid": str(sid)} if needs_sid else {}, node_rotation=rot)
        out[name] = build_system(doc).system
    return out


def _state(s, rng):
    """A random state: positions of order 0.3 m, unit quaternions, elastic q of order 0.05,
    velocities of order 1 (m/s, rad/s, 1/s)."""
    x = s.x0()
    for ix in s.ix:
        x[ix[:3]] = 0.3 * rng.standard_normal(3)
        qt = rng.standard_normal(4)
        x[ix[3:7]] = qt / np.linalg.norm(qt)
        x[ix[7:]] = 0.05 * rng.standard_normal(len(ix) - 7)
    return x, rng.standard_normal(s.nv)


def _markers(s, t, x, u):
    """The reference marker state, as System.evaluate makes it."""
    return s.evaluate(t, x, u, jacobian=True, jets=False, forces=False)["ms"]


def _close(got, ref, what):
    scale = max(np.abs(ref).max(initial=0.0), 1e-300)
    err = np.abs(got - ref).max(initial=0.0)
    assert got.shape == ref.shape, what
    assert err <= TOL * scale, f"{what}: {err:.3e} of {scale:.3e}"


def _joints(s, ms, t, jacobian, jets):
    m, nv = s.m_all, s.nv
    g, gd, gdd = np.zeros(m), np.zeros(m), np.zeros(m)
    G, Gf = np.zeros((m, nv + 1)), np.zeros((m, nv + 1))
    kj.joints_eval(kj.pack_joints(s), t, ms.p, ms.A, ms.pd, ms.Ad, ms.pdd, ms.Add, ms.MJ, ms.MJf, ms.cols,
                   nv, jacobian, jets, g, G, Gf, gd, gdd)
    return {"g": g, "G": G[:, :nv], "Gf": Gf[:, :nv], "gdot": gd, "gddot": gdd}


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_joint_rows_jacobians_and_jets_equal_the_reference(systems, name):
    s = systems[name]
    rng = np.random.default_rng(7)
    for t in TIMES:
        x, u = _state(s, rng)
        ms = _markers(s, t, x, u)
        for jacobian, jets in ((True, True), (True, False), (False, True), (False, False)):
            ref = s.joints.evaluate(ms, t, s.nv, jacobian=jacobian, jets_pass=jets)
            got = _joints(s, ms, t, jacobian, jets)
            for key in ref:
                if key != "grads":
                    _close(got[key], ref[key], f"{name} t={t} {key} jacobian={jacobian} jets={jets}")
            if not jacobian:
                assert not got["G"].any() and not got["Gf"].any()
            if not jets:
                assert not got["gdot"].any() and not got["gddot"].any()
        out = np.full(s.m_all, np.nan)
        kj.joints_g_t(kj.pack_joints(s), t, out)
        _close(out, s.joints.g_t(t), f"{name} g_t t={t}")


def test_every_joint_type_and_drive_is_covered(systems):
    s = systems["every_joint"]
    kinds = {jt.type for jt in s.joint_list}
    assert kinds == set(kj.JOINT_CODES)
    assert {jt.drive.kind for jt in s.joint_list if jt.drive} == set(kj.DRIVE_CODES)
    assert {jt.type for jt in s.joint_list if jt.drive} == {"revolute", "cylindrical"}
    assert {e.type for e in s.force_list} == set(kf.FORCE_CODES)
    assert {e.frame for e in s.force_list if e.type == "node_load"} == set(kf.LOAD_FRAMES)
    assert any(e.type == "rotational_spring_damper" and e.joint < 0 for e in s.force_list)
    # the drive rows of the random states wrap: theta - theta_d far outside (-pi, pi] before the wrap
    assert 6.0 * (20.0 - 1.0) > 10 * np.pi


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_generalized_forces_equal_the_reference(systems, name):
    s = systems[name]
    rng = np.random.default_rng(11)
    fp = kf.pack_forces(s)
    assert kf.forces_need_multipliers(fp) == s.forces.needs_multipliers
    for t in TIMES:
        x, u = _state(s, rng)
        ms = _markers(s, t, x, u)
        lam = rng.standard_normal(s.m_all)
        for use_lam, load_factor in ((True, 1.0), (False, 0.37), (True, 2.5)):
            Q = np.zeros(s.nv + 1)
            kf.forces_eval(fp, ms.p, ms.A, ms.pd, ms.omega, ms.Rbody, ms.W, ms.cols,
                           lam if use_lam else np.zeros(0), use_lam, load_factor, Q)
            ref = s.forces.evaluate(ms, s.nv, lam if use_lam else None, load_factor)
            _close(Q[: s.nv], ref, f"{name} Q t={t} lam={use_lam} factor={load_factor}")


def test_friction_follows_the_normal_reaction(systems):
    """The friction elements are not idle in the comparison: the multipliers change Q."""
    s = systems["every_joint"]
    rng = np.random.default_rng(3)
    x, u = _state(s, rng)
    ms = _markers(s, 0.0, x, u)
    fp = kf.pack_forces(s)
    Qs = []
    for lam in (np.zeros(s.m_all), rng.standard_normal(s.m_all)):
        Q = np.zeros(s.nv + 1)
        kf.forces_eval(fp, ms.p, ms.A, ms.pd, ms.omega, ms.Rbody, ms.W, ms.cols, lam, True, 1.0, Q)
        Qs.append(Q)
    assert np.abs(Qs[1] - Qs[0]).max() > 1e-3


def test_packs_have_one_numba_type_for_every_system(systems):
    """One compilation serves every system: with and without joints, with and without forces."""
    assert not systems["no_joints"].joint_list and not systems["double"].force_list
    jt = {numba.typeof(kj.pack_joints(s)) for s in systems.values()}
    ft = {numba.typeof(kf.pack_forces(s)) for s in systems.values()}
    assert len(jt) == 1 and len(ft) == 1, (jt, ft)
    assert len(kj.pack_joints(systems["every_joint"])) == len(kj.JOINT_PACK_FIELDS)
    assert len(kf.pack_forces(systems["every_joint"])) == len(kf.FORCE_PACK_FIELDS)
