"""The compiled generalized-alpha path (mbs.kernel_system, mbs.kernel_galpha) against the reference.

- the whole system evaluation (bodies, markers, force elements, joints, active rows) equals
  ``System.evaluate`` to 1e-12 of each array's largest entry at random states: the same formulas in
  the same order, so only round-off may differ;
- the dense LU and the velocity projection equal scipy's LU and ``System._schur_step`` to 1e-12;
- a run on the compiled path and on the reference path reach the same state: the two differ only in
  the iteration matrix (analytic modified Newton against coloured finite differences), so their
  iterates differ by the Newton tolerance; the bound 1e-7 m on a 1 m pendulum is 10 x that tolerance
  (atol 1e-10 x newton_tol 1, scaled) summed over the 200 steps, measured 1e-10 .. 1e-9;
- the finite-difference fallback of the kernel gives the same run;
- the option is checked like every option.
"""

import numpy as np
import pytest
import scipy.linalg as sla

from mbs_helpers import DATA, fixture_text, sid_file, write_system

pytest.importorskip("numba")

from mbs import kernel_galpha as kg  # noqa: E402
from mbs import kernel_linalg as kl  # noqa: E402
from mbs.kernel_system import CompiledSystem  # noqa: E402

BENDING3 = fixture_text("modeset_tangent_bending3.toml")


def _system(path, overrides=None):
    from mbs.statics import assemble
    from mbs.system_file import build_system, load_system_file

    doc = load_system_file(path, overrides or {})
    s = build_system(doc).system
    x, u = assemble(s, 0.0, s.x0(), s.u0())
    return s, x, u


def _random_state(s, x, u, rng):
    from mbs.rotations import normalize_quat

    x = x.copy()
    u = rng.normal(size=s.nv) * 0.5
    for k in range(len(s.bodies)):
        ix = s.ix[k]
        x[ix[:3]] += rng.normal(size=3) * 0.1
        x[ix[3:7]] = normalize_quat(rng.normal(size=4))
        x[ix[7:]] = rng.normal(size=len(ix) - 7) * 1e-3
    return x, u


TRIPLE = fixture_text("mbs_rigid_double.toml").replace(
    'angle = 0.3\n', 'angle = 0.3\npoints = { tip = [1.0, 0.0, 0.0] }\n', 1).replace(
    'end = { position = [0.0, 0.0, 0.0] }', 'end = { position = [0.0, 0.0, 0.0] }\ntip = { position = [1.0, 0.0, 0.0] }')
TEE_MODES = fixture_text("modeset_tee_pendulum.toml")
SYSTEMS = [("mbs_rigid_pendulum.toml", None), ("triple", None), ("mbs_axis_springs.toml", None),
           ("mbs_cylindrical.toml", None), ("mbs_node_load_arm.toml", None), ("mbs_system_file_fourbar.toml", None),
           ("mbs_stiffening_spinup.toml", "kane"), ("mbs_flexible_spherical_pendulum.toml", "tee"),
           ("mbs_flexible_cantilever.toml", "bending3")]


def _path(name):
    return write_system(TRIPLE, "kernel_triple") if name == "triple" else DATA / name


def _sid_overrides(kind):
    if kind is None:
        return {}
    if kind == "bending3":
        return {"sid": str(sid_file(BENDING3))}
    if kind == "tee":
        return {"sid": str(sid_file(TEE_MODES, model=fixture_text("tee_frame3d.toml")))}
    from mbs_helpers import KANE_MODEL, KANE_MODESET

    return {"sid": str(sid_file(KANE_MODESET, KANE_MODEL))}


def _close(a, b, what):
    scale = max(float(np.abs(b).max(initial=0.0)), 1e-300)
    assert np.abs(a - b).max(initial=0.0) <= 1e-12 * scale, (what, np.abs(a - b).max(), scale)


@pytest.mark.parametrize("name, kind", SYSTEMS)
def test_compiled_evaluation_equals_reference(name, kind):
    s, x0, u0 = _system(_path(name), _sid_overrides(kind))
    cs = CompiledSystem(s)
    rng = np.random.default_rng(7)
    for trial in range(3):
        x, u = _random_state(s, x0, u0, rng)
        lam = rng.normal(size=s.m)
        for kw in ({}, {"jets": False, "lam": lam}, {"jacobian": False, "jets": False, "forces": False},
                   {"load_factor": 0.4}):
            ref = s.evaluate(0.3, x, u, **kw)
            got = cs.evaluate(0.3, x, u, **kw)
            for key in got:
                _close(got[key], ref[key], f"{name} {kw} {key}")


def test_lu_and_projection_equal_scipy():
    rng = np.random.default_rng(3)
    n = 40
    A = rng.normal(size=(n, n))
    A[:20, 25:] = 0.0  # zero blocks, as multibody matrices have
    b = rng.normal(size=n)
    LU = A.copy()
    piv = np.zeros(n, dtype=np.int64)
    assert kl.lu_factor(LU, piv)
    y = b.copy()
    kl.lu_solve(LU, piv, y)
    ref = sla.lu_solve(sla.lu_factor(A), b)
    assert np.abs(y - ref).max() <= 1e-12 * np.abs(ref).max()
    assert not kl.lu_factor(np.zeros((3, 3)), np.zeros(3, dtype=np.int64))
    # the block factorisation of a saddle-point matrix with a block-diagonal mass part (3 bodies)
    b0, bn = np.array([0, 5, 12]), np.array([5, 7, 4])
    nv, m = 16, 6
    Jm = np.zeros((nv + m, nv + m))
    for o, k in zip(b0, bn):
        Jm[o:o + k, o:o + k] = rng.normal(size=(k, k)) + 5.0 * np.eye(k)
    Jm[:nv, nv:] = rng.normal(size=(nv, m))
    Jm[nv:, :nv] = rng.normal(size=(m, nv)) * (rng.random((m, nv)) < 0.4)
    rhs = rng.normal(size=nv + m)
    ref = np.linalg.solve(Jm, rhs)
    F = Jm.copy()
    piv = np.zeros(nv + m, dtype=np.int64)
    Y, S, spiv = np.zeros((nv, m)), np.zeros((m, m)), np.zeros(m, dtype=np.int64)
    assert kl.block_factor(F, nv, b0, bn, piv, Y, S, spiv)
    z = rhs.copy()
    kl.block_solve(F, nv, b0, bn, piv, Y, S, spiv, z)
    assert np.abs(z - ref).max() <= 1e-11 * np.abs(ref).max()
    # the projection against the reference's _schur_step on a real system
    s, x, u = _system(_path("triple"))
    ev = s.evaluate(0.0, x, u)
    r = rng.normal(size=s.m)
    out = np.zeros(s.nv)
    kl.schur_step(np.ascontiguousarray(ev["M"]), np.ascontiguousarray(ev["G"]), r, out)
    ref = s._schur_step(ev["M"], ev["G"], r)
    assert np.abs(out - ref).max() <= 1e-12 * max(np.abs(ref).max(), 1.0)
    cs = CompiledSystem(s)
    kl.block_schur_step(np.ascontiguousarray(ev["M"]), np.ascontiguousarray(ev["G"]), r, out, cs.b0, cs.bn)
    assert np.abs(out - ref).max() <= 1e-12 * max(np.abs(ref).max(), 1.0)


@pytest.mark.parametrize("name, kind", [("triple", None), ("mbs_flexible_spherical_pendulum.toml", "tee")])
def test_compiled_projections_equal_reference(name, kind):
    from flexsid.errors import NumericalError

    s, x, u = _system(_path(name), _sid_overrides(kind))
    rng = np.random.default_rng(5)
    xp = s.retract(x, rng.normal(size=s.nv) * 1e-3)
    up = u + rng.normal(size=s.nv)
    ref_x = s.project_positions(0.1, xp, tol=1e-13)
    ref_u = s.project_velocities(0.1, ref_x, up)
    s.compiled = CompiledSystem(s)
    got_x = s.project_positions(0.1, xp, tol=1e-13)
    got_u = s.project_velocities(0.1, got_x, up)
    assert np.abs(got_x - ref_x).max() <= 1e-12
    # the velocity correction solves G M^-1 G^T y = r by least squares (condition about 1e4 here): its
    # round-off is cond x eps, a few 1e-12 (measured 6e-12 of the largest velocity)
    assert np.abs(got_u - ref_u).max() <= 1e-10 * np.abs(ref_u).max()
    xs, us, g0 = s.compiled.sample(0.1, xp, up, tol=1e-13, maxiter=5)  # one call per sample of a run
    assert np.abs(xs - ref_x).max() <= 1e-12 and np.abs(us - ref_u).max() <= 1e-10 * np.abs(ref_u).max()
    s.compiled = None
    assert g0 == pytest.approx(np.abs(s.evaluate(0.1, s.normalize(xp), u)["g"]).max(), rel=1e-12)
    s.compiled = CompiledSystem(s)
    with pytest.raises(NumericalError, match="cannot assemble the positions .* after 1 iterations"):
        s.project_positions(0.1, s.retract(x, rng.normal(size=s.nv) * 0.1), tol=1e-13, maxiter=1)


def _run(path, overrides, kernel, fd=False, t_end=0.2):
    from mbs.dynamics import Sampling, simulate

    s, x, u = _system(path, overrides)
    opts = {"step": 1e-3, "spectral_radius": 0.9, "rtol": 1e-8, "atol": 1e-10, "kernel": kernel}
    if fd:  # the kernel's finite-difference iteration matrix from the first step
        import mbs.dynamics as dyn

        real = dyn.make_integrator

        def patched(*a, **k):
            integ = real(*a, **k)
            integ._compiled["ist"][kg.I_JAC_MODE] = 1
            return integ

        dyn.make_integrator = patched
        try:
            res = simulate(s, t_end, x0=x, u0=u, method="generalized-alpha", options=opts,
                           sampling=Sampling(step=0.05, progress=False))
        finally:
            dyn.make_integrator = real
    else:
        res = simulate(s, t_end, x0=x, u0=u, method="generalized-alpha", options=opts,
                       sampling=Sampling(step=0.05, progress=False))
    return res


@pytest.mark.parametrize("name, kind", [("triple", None), ("mbs_flexible_spherical_pendulum.toml", "tee")])
def test_compiled_run_equals_reference_run(name, kind):
    ov = _sid_overrides(kind)
    ref = _run(_path(name), ov, "reference")
    got = _run(_path(name), ov, "compiled")
    assert got.stats["kernel"] == "compiled" and ref.stats["kernel"] == "reference"
    assert got.stats["steps"] == ref.stats["steps"] == 200
    assert np.abs(got.x[-1] - ref.x[-1]).max() < 1e-7, np.abs(got.x[-1] - ref.x[-1]).max()
    fd = _run(_path(name), ov, "compiled", fd=True)
    assert np.abs(fd.x[-1] - ref.x[-1]).max() < 1e-7, np.abs(fd.x[-1] - ref.x[-1]).max()
    assert "finite differences" in fd.stats["integrator"]


def test_kernel_option_is_checked(tmp_path):
    from flexsid.errors import InputError
    from mbs.integrators import check_options

    with pytest.raises(InputError, match="kernel.*one of"):
        check_options("generalized-alpha", {"kernel": "fast"})
    with pytest.raises(InputError, match="belongs to"):
        check_options("BDF", {"kernel": "compiled"})
    text = fixture_text("mbs_rigid_pendulum.toml").replace('method = "DOP853"', 'method = "generalized-alpha"')
    p = write_system(text.rstrip("\n") + '\nkernel = "reference"\nstep = 0.01\n', "kernel_option")
    from mbs_helpers import run_file

    rec = run_file(p, {"t_end": 0.1})
    assert next(iter(rec.values()))["integrator"]["kernel"] == "reference"
