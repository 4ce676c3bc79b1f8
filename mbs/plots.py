"""PNG plots (matplotlib, Agg): configurations in the x-y plane and time histories.

Flexible bodies are drawn from the SID's mesh and full-field mode shapes when the file has them
(points + sum_k displacement_k q_k, placed by r + R (.)), else through their node frames; rigid
bodies through their origin, centre of mass and points; joints as circles.
"""

from __future__ import annotations

import numpy as np

from flexsid.atomic import atomic_path


def _body_polyline(bd, r, R, q):
    sid = bd.sid
    if (sid is not None and sid.mesh is not None and sid.fields is not None and "displacement" in sid.fields
            and "line" in sid.mesh.get("cells", {})):
        pts = np.asarray(sid.mesh["points"], dtype=float)
        disp = np.tensordot(q, np.asarray(sid.fields["displacement"], dtype=float), axes=(0, 0)) if bd.nq else 0.0
        loc = (pts + disp)[np.argsort(pts[:, 0])]
        return r + loc @ R.T
    pts = [np.zeros(3)]
    for nd in bd.nodes.values():
        pts.append(nd.o0 + nd.o1 @ q if bd.nq else nd.o0)
    if bd.nq == 0 and bd.mass > 0:
        pts.insert(1, bd.S0 / bd.mass)
    P = np.array(pts)
    if bd.nq:
        P = P[np.argsort(P[:, 0])]
    return r + P @ R.T


def plot_configurations(results: dict, path, title: str = "") -> None:
    """The final configuration of every analysis, projected on the x-y plane."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .rotations import quat_to_matrix

    fig, ax = plt.subplots(figsize=(7, 5.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for n, (name, res) in enumerate(results.items()):
        if "_state" not in res:  # a failed run has no final configuration
            continue
        built = res["_built"]
        sysm = built.system
        x = res["_state"]["x"]
        c = colors[n % len(colors)]
        for b, bs in enumerate(sysm.bodies):
            ix = sysm.ix[b]
            r, R, q = x[ix[:3]], quat_to_matrix(x[ix[3:7]]), x[ix[7:]]
            P = _body_polyline(bs.data, r, R, q)
            ax.plot(P[:, 0], P[:, 1], "-", color=c, lw=2 if bs.data.nq else 3,
                    label=name if b == 0 else None)
        ms = sysm.evaluate(res["t"], x, np.zeros(sysm.nv), jacobian=False, jets=False, forces=False)["ms"]
        for jt in sysm.joint_list:
            p = ms.p[jt.j]
            ax.plot(p[0], p[1], "o", mfc="white", mec=c, ms=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "configurations")
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    plt.close(fig)


def plot_histories(results: dict, path, max_columns: int = 8) -> bool:
    """Time histories of the named outputs of the dynamic analyses; False when there are none."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dyn = {k: r for k, r in results.items() if "time_series" in r}
    if not dyn:
        return False
    cols = []
    for r in dyn.values():
        for c in r["time_series"]["columns"]:
            if c not in cols:
                cols.append(c)
    cols = [c for c in cols if not c.endswith(".z") and "multipliers" not in c and "inertial" not in c][:max_columns]
    if not cols:
        return False
    fig, axs = plt.subplots(len(cols), 1, figsize=(8, 1.8 * len(cols) + 0.6), sharex=True, squeeze=False)
    for name, r in dyn.items():
        ts = r["time_series"]
        for ax, c in zip(axs[:, 0], cols):
            if c in ts["columns"]:
                ax.plot(ts["t"], ts["columns"][c], label=name)
    for ax, c in zip(axs[:, 0], cols):
        ax.set_ylabel(c, fontsize=7)
        ax.grid(True, alpha=0.3)
    axs[-1, 0].set_xlabel("t [s]")
    axs[0, 0].legend(fontsize=7, loc="best")
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)
    return True
