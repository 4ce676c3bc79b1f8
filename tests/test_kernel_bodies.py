"""The compiled body terms and marker kinematics (mbs.kernel_bodies, mbs.kernel_markers) against the
numpy reference (BodyGroup.evaluate, MarkerSet.evaluate through System.evaluate).

Both evaluate the same formulas from the same arrays (the pack is read from the system's own body
groups and marker set), in a different order of summation, so they may differ by round-off only:
1e-12 of each array's largest entry is a few hundred ulps of the sums of at most n^2 (n <= 8)
products. The systems cover rigid bodies, a mixed rigid/flexible system, the three node-rotation
branches (exponential planar, exponential general on a 3D SID with psi.M1, linear), ground markers,
second-order inertia on and off, stiffening off, and a body with Ge.M1 and Gr.M1 filled in at random.
The states are random (unit quaternions, q from 1e-7, which takes the series branch of exp, to 0.3).

Compile time: the numba kernels compile on the first call (measured 19 to 21 s wall for the body
kernels and markers_eval, on the shared 2-core machine at load average 1 to 2) and are cached on disk
(cache=True, mbs/__pycache__); with the cache the whole file runs in about 10 s (of which about 1.3 s
is loading the kernels).
"""

import copy

import numpy as np
import pytest
from mbs_helpers import DATA, KANE_MODEL, fixture_text, sid_file

numba = pytest.importorskip("numba")

from mbs import kernel_bodies as kb  # noqa: E402
from mbs import kernel_markers as km  # noqa: E402
from mbs.assembly import BodyInSystem, System  # noqa: E402

TEE_MODES = fixture_text("modeset_tee_pendulum.toml")
RTOL = 1e-12


def _text(name):
    text = fixture_text(name + ".toml")
    if name == "mbs_rigid_double":  # the points the joints name, as tests/test_mbs_rigid.py adds them
        text = text.replace("angle = 0.3\n", "angle = 0.3\npoints = { tip = [1.0, 0.0, 0.0] }\n", 1)
        text = text.replace("end = { position = [0.0, 0.0, 0.0] }",
                            "end = { position = [0.0, 0.0, 0.0] }\ntip = { position = [1.0, 0.0, 0.0] }")
    if name == "mbs_rigid_top":
        text = text.replace("com = [0.0, 0.0, 0.1]", "com = [0.0, 0.0, 0.1]\npoints = { c = [0.0, 0.0, 0.1] }")
    return text


def _sid(kind):
    if kind == "C7":
        return sid_file("C7")
    if kind == "kane":
        return sid_file(fixture_text("mbs_stiffening_kane_bending.toml"), model=KANE_MODEL)
    if kind == "tee":
        return sid_file(TEE_MODES, model=fixture_text("tee_frame3d.toml"))
    p8 = DATA / "pendulum8"
    return sid_file(str(p8 / "clamped8.toml"), model=str(p8 / "link.toml"))


# (system file, SID, load_system_file keywords, text replacements)
CASES = {
    "rigid_pendulum": ("mbs_rigid_pendulum", None, {}, ()),
    "rigid_top": ("mbs_rigid_top", None, {}, ()),
    "rigid_double": ("mbs_rigid_double", None, {}, ()),
    "cantilever": ("mbs_flexible_cantilever", "C7", {}, ()),
    "cantilever_linear": ("mbs_flexible_cantilever", "C7", {"node_rotation": "linear"}, ()),
    "hanging_mixed": ("mbs_flexible_hanging", "C7", {}, ()),
    "spinup": ("mbs_stiffening_spinup", "kane", {}, ()),
    "spinup_unstiffened": ("mbs_stiffening_spinup", "kane", {"stiffening": False}, ()),
    "spherical_3d": ("mbs_flexible_spherical_pendulum", "tee", {}, ()),
    "spherical_3d_linear": ("mbs_flexible_spherical_pendulum", "tee", {"node_rotation": "linear"}, ()),
    "pendulum8_second_order": ("pendulum8/swing", "link8", {}, ()),
    "pendulum8_first_order": ("pendulum8/swing", "link8", {},
                              (('inertia = "second_order"', 'inertia = "first_order"'),)),
}


def _build(case, tmp_path):
    from mbs.system_file import build_system, load_system_file

    name, sid, kw, repl = CASES[case]
    text = _text(name)
    for a, b in repl:
        assert a in text
        text = text.replace(a, b)
    if sid is not None:
        text = text.replace('"$sid"', '"' + str(_sid(sid)).replace("\\", "/") + '"')
        text = text.replace('"link.sid.h5"', '"' + str(_sid(sid)).replace("\\", "/") + '"')
    path = tmp_path / "system.toml"
    path.write_text(text)
    return build_system(load_system_file(path, {}, **kw)).system


def _with_gyroscopic_m1(system, seed=3):
    """The system with its flexible bodies given random Ge.M1 and Gr.M1 (no SID here has them)."""
    rng = np.random.default_rng(seed)
    bodies = []
    for b in system.bodies:
        d = copy.copy(b.data)
        n = d.nq
        if n:
            d.Ge1 = rng.normal(size=(n, n, 3, n))
            d.Gr1 = rng.normal(size=(3, n, 3, n))
        bodies.append(BodyInSystem(d, b.x0, b.u0))
    return System(system.name, bodies, system.marker_list, system.joint_list, system.force_list,
                  gravity=system.gravity, node_rotation=system.node_rotation)


def _random_state(s, rng, qscale):
    x, u = s.x0().copy(), rng.normal(size=s.nv)
    for k in range(len(s.bodies)):
        ix = s.ix[k]
        x[ix[:3]] = rng.normal(size=3)
        p = rng.normal(size=4)
        x[ix[3:7]] = p / np.linalg.norm(p)
        x[ix[7:]] = rng.normal(size=len(ix) - 7) * qscale
    return x, u


def _close(a, b, what):
    scale = max(float(np.abs(b).max(initial=0.0)), 1e-300)
    err = float(np.abs(a - b).max(initial=0.0))
    assert err <= RTOL * scale, (what, err, scale)


def _kernel_state(s, x, u, load_factor=1.0):
    bp, mp = kb.pack_bodies(s), km.pack_markers(s)
    nv, nb, nM, nvmax = s.nv, len(s.bodies), s.markers.nM, s.markers.nvmax
    M, Q, R = np.zeros((nv, nv)), np.zeros(nv), np.zeros((nb, 3, 3))
    kb.bodies_eval(bp, x, u, np.ascontiguousarray(s.gravity), load_factor, M, Q, R)
    ms = {k: np.zeros(shape) for k, shape in (("p", (nM, 3)), ("A", (nM, 3, 3)), ("pd", (nM, 3)),
                                              ("Ad", (nM, 3, 3)), ("pdd", (nM, 3)), ("Add", (nM, 3, 3)),
                                              ("omega", (nM, 3)), ("Rbody", (nM, 3, 3)),
                                              ("MJ", (nM, 12, nvmax)), ("MJf", (nM, 12, nvmax)),
                                              ("W", (nM, 6, nvmax)))}
    km.markers_eval(mp, x, u, R, True, *ms.values())
    return M, Q, R, ms, mp


def _check_state(s, x, u, load_factor=1.0):
    ev = s.evaluate(0.0, x, u, forces=False, load_factor=load_factor)
    M, Q, R, ms, mp = _kernel_state(s, x, u, load_factor)
    _close(M, ev["M"], "M")
    _close(Q, ev["Qbody"], "Qbody")
    Rref = np.zeros_like(R)
    for gi, members in enumerate(s.g_bodies):
        Rref[members] = ev["Rg"][gi]
    _close(R, Rref, "R")
    for k, v in ms.items():
        _close(v, getattr(ev["ms"], k), k)
    assert np.array_equal(mp[3], s.markers.cols)


@pytest.mark.parametrize("case", list(CASES))
def test_bodies_and_markers_equal_the_reference(case, tmp_path):
    s = _build(case, tmp_path)
    rng = np.random.default_rng(11)
    for qscale, lf in ((1e-7, 1.0), (1e-3, 0.7), (0.3, 1.0)):
        x, u = _random_state(s, rng, qscale)
        _check_state(s, x, u, lf)


@pytest.mark.parametrize("case", ["spherical_3d", "cantilever_linear"])
def test_gyroscopic_first_order_terms_equal_the_reference(case, tmp_path):
    s = _with_gyroscopic_m1(_build(case, tmp_path))
    assert kb.pack_bodies(s)[0][0, kb.HAS_GE1] == 1
    rng = np.random.default_rng(5)
    for qscale in (1e-3, 0.3):
        _check_state(s, *_random_state(s, rng, qscale))


def test_branches_and_second_order_flags_are_the_references(tmp_path):
    """The cases above take the branches they are meant to cover."""
    def branches(case):
        return set(km.pack_markers(_build(case, tmp_path))[0][:, km.BRANCH].tolist())

    assert branches("cantilever") == {km.GROUND, km.EXP_PLANAR}
    assert branches("spherical_3d") == {km.GROUND, km.EXP_GENERAL}
    assert branches("spherical_3d_linear") == {km.GROUND, km.LINEAR}
    assert branches("hanging_mixed") == {km.GROUND, km.EXP_PLANAR, km.RIGID}
    assert km.pack_markers(_build("spherical_3d", tmp_path))[0][1:, km.HAS_PSI1].all()
    assert kb.pack_bodies(_build("pendulum8_second_order", tmp_path))[0][0, kb.HAS_J2] == 1
    assert kb.pack_bodies(_build("pendulum8_first_order", tmp_path))[0][0, kb.HAS_J2] == 0


@pytest.mark.parametrize("case", ["hanging_mixed", "spherical_3d", "rigid_double"])
def test_retract_normalize_xdot_equal_the_reference(case, tmp_path):
    s = _build(case, tmp_path)
    bp = kb.pack_bodies(s)
    rng = np.random.default_rng(2)
    x, u = _random_state(s, rng, 0.1)
    for scale in (1e-8, 0.5):  # both branches of quat_from_rotvec (|dpi| below and above 1e-6)
        dxi = rng.normal(size=s.nv) * scale
        out = np.zeros(s.nx)
        kb.retract(bp, x, dxi, out)
        _close(out, s.retract(x, dxi), "retract")
    out = np.zeros(s.nx)
    kb.xdot(bp, x, u, out)
    _close(out, s.xdot(x, u), "xdot")
    xs = x.copy()
    for k in range(len(s.bodies)):
        xs[s.ix[k][3:7]] *= 1.0 + rng.random()
    xn = xs.copy()
    kb.normalize(bp, xn)
    _close(xn, s.normalize(xs), "normalize")


def test_stiffness_is_ke_plus_ksigma1_and_damping_de(tmp_path):
    s = _build("hanging_mixed", tmp_path)
    bp = kb.pack_bodies(s)
    K, D = np.zeros((s.nv, s.nv)), np.zeros((s.nv, s.nv))
    kb.bodies_stiffness(bp, s.x0(), K, D)
    Kw, Dw = np.zeros_like(K), np.zeros_like(D)
    for k, b in enumerate(s.bodies):
        e = s.iv[k][6:]
        Kw[np.ix_(e, e)] = b.data.Ke + b.data.ksigma1
        Dw[np.ix_(e, e)] = b.data.De
    assert np.abs(Kw).max() > 0
    assert np.array_equal(K, Kw) and np.array_equal(D, Dw)


def test_pack_types_are_the_same_for_every_system(tmp_path):
    """One compilation serves every system: the packs' numba types do not depend on the system."""
    a = _build("rigid_pendulum", tmp_path)
    b = _with_gyroscopic_m1(_build("spherical_3d", tmp_path))
    assert numba.typeof(kb.pack_bodies(a)) == numba.typeof(kb.pack_bodies(b))
    assert numba.typeof(km.pack_markers(a)) == numba.typeof(km.pack_markers(b))
