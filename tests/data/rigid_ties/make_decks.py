"""Decks with rigid and averaging ties on a steel bar 0.5 x 0.06 x 0.04 m (x, y, z), 10 x 3 x 2
trilinear bricks, for tests/test_deck_rigid_ties.py.

Grid / node ids: 1 + 12 ix + 3 iy + iz (ix 0..10 along x, iy 0..3, iz 0..2): the root face x = 0
holds 1..12, the tip face x = L 121..132. Masters that belong to no element: 9001 (root, off the
face at x = -0.05), 9002 (tip, off-centre at x = 0.56), 9003 (CalculiX's ROT NODE of the tip).

Writes (next to this script):

- ``bar_rbe2.bdf``     Nastran: CHEXA, PSOLID, MAT1, RBE2 101 (9001 -> 1 THRU 12), RBE2 102 (9002 -> the
                       tip grids listed one by one over continuation lines)
- ``bar_sets.bdf``     the same mesh without RBE2, with SET1 101 and SET1 102 holding the same grids
- ``bar_rbe3.bdf``     the mesh with RBE2 101 and an RBE3 201 at the tip (REFGRID 9002, weights 1.0 on
                       the tip's corner grids, 2.0 on the others)
- ``bar_rigid.inp``    CalculiX: *NODE, *ELEMENT C3D8, *NSET ROOT / TIP, *RIGID BODY, NSET=TIP,
                       REF NODE=9002, ROT NODE=9003, and a *STATIC step: ROOT held in 1-3, *CLOAD at
                       9002 (forces 2, 3) and 9003 (its DOF 1: the moment about x), *NODE PRINT of U at
                       9002 and 9003
- ``bar_coupling.inp`` Abaqus: the same mesh, *KINEMATIC COUPLING at 9001 on ROOT, *COUPLING with an
                       element-based *SURFACE (faces S4 of the tip bricks) and *DISTRIBUTING at 9002

With ``--run`` (needs ``ccx``), runs ccx on bar_rigid.inp and keeps bar_rigid.dat (and .frd).

Usage: python tests/data/rigid_ties/make_decks.py [--run]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path


HERE = Path(__file__).resolve().parent
L, W, H = 0.5, 0.06, 0.04  # m
NX, NY, NZ = 10, 3, 2
E, NU, RHO = 2.1e11, 0.3, 7850.0
ROOT_MASTER = (-0.05, 0.03, 0.02)
TIP_MASTER = (0.56, 0.035, 0.025)
LOADS = {"fy": 100.0, "fz": -50.0, "mx": 20.0}  # N, N, N m at the tip master


def gid(ix, iy, iz):
    return 1 + (NY + 1) * (NZ + 1) * ix + (NZ + 1) * iy + iz


def grids():
    return [(gid(ix, iy, iz), (L * ix / NX, W * iy / NY, H * iz / NZ))
            for ix in range(NX + 1) for iy in range(NY + 1) for iz in range(NZ + 1)]


def bricks():
    out = []
    for ix in range(NX):
        for iy in range(NY):
            for iz in range(NZ):
                b = [gid(ix, iy, iz), gid(ix + 1, iy, iz), gid(ix + 1, iy + 1, iz), gid(ix, iy + 1, iz)]
                t = [gid(ix, iy, iz + 1), gid(ix + 1, iy, iz + 1), gid(ix + 1, iy + 1, iz + 1), gid(ix, iy + 1, iz + 1)]
                out.append(b + t)  # corners bottom then top: VTK's hexahedron = Abaqus C3D8 = Nastran CHEXA 8
    return out


ROOT = [gid(0, iy, iz) for iy in range(NY + 1) for iz in range(NZ + 1)]
TIP = [gid(NX, iy, iz) for iy in range(NY + 1) for iz in range(NZ + 1)]


def fields(name, values):
    """Small-field lines of a card (8 data fields a line, '+' continuations)."""
    vals = [str(v) for v in values]
    lines = [f"{name:<8s}" + "".join(f"{v:<8s}" for v in vals[:8])]
    for k in range(8, len(vals), 8):
        lines.append("+       " + "".join(f"{v:<8s}" for v in vals[k:k + 8]))
    return [ln.rstrip() for ln in lines]


def real(x):
    return f"{x:.5g}" if "." in f"{x:.5g}" or "e" in f"{x:.5g}" else f"{x:.5g}."


def nastran(extra):
    out = ["$ steel bar 0.5 x 0.06 x 0.04 m, 10 x 3 x 2 CHEXA (tests/data/rigid_ties/make_decks.py)", "SOL 103",
           "CEND", "BEGIN BULK"]
    for g, (x, y, z) in grids():
        out.append(f"GRID,{g},,{x!r},{y!r},{z!r}")
    for k, b in enumerate(bricks(), start=1):
        out.append("CHEXA,{},7,{}".format(k, ",".join(map(str, b[:6]))))
        out.append(",{},{}".format(*b[6:]))
    out += ["PSOLID,7,3", f"MAT1,3,{E!r},,{NU!r},{RHO!r}"]
    out += extra
    out.append("ENDDATA")
    return "\n".join(out) + "\n"


def masters():
    return [f"GRID,9001,,{ROOT_MASTER[0]!r},{ROOT_MASTER[1]!r},{ROOT_MASTER[2]!r}",
            f"GRID,9002,,{TIP_MASTER[0]!r},{TIP_MASTER[1]!r},{TIP_MASTER[2]!r}"]


def tip_weight(g):
    iy, iz = divmod(g - gid(NX, 0, 0), NZ + 1)
    return 1.0 if iy in (0, NY) and iz in (0, NZ) else 2.0


def abaqus_mesh(extra_nodes):
    out = ["*HEADING", "steel bar 0.5 x 0.06 x 0.04 m, 10 x 3 x 2 C3D8 (tests/data/rigid_ties/make_decks.py)",
           "*NODE, NSET=NALL"]
    out += [f"{g}, {x!r}, {y!r}, {z!r}" for g, (x, y, z) in grids()]
    out.append("*NODE, NSET=REFS")
    out += extra_nodes
    out.append("*ELEMENT, TYPE=C3D8, ELSET=EALL")
    out += [", ".join(map(str, [k] + b)) for k, b in enumerate(bricks(), start=1)]
    out += ["*NSET, NSET=ROOT", ", ".join(map(str, ROOT)), "*NSET, NSET=TIP", ", ".join(map(str, TIP)),
            "*MATERIAL, NAME=STEEL", "*ELASTIC", f"{E!r}, {NU!r}", "*DENSITY", f"{RHO!r}",
            "*SOLID SECTION, ELSET=EALL, MATERIAL=STEEL"]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="store_true", help="run ccx on bar_rigid.inp")
    args = ap.parse_args()
    rbe2 = fields("RBE2", [101, 9001, 123456, 1, "THRU", 12]) + fields("RBE2", [102, 9002, 123456] + TIP)
    (HERE / "bar_rbe2.bdf").write_text(nastran(masters() + rbe2))
    (HERE / "bar_sets.bdf").write_text(nastran(["SET1,101,1,THRU,12"] + fields("SET1", [102] + TIP)))
    groups = {}
    for g in TIP:
        groups.setdefault(tip_weight(g), []).append(g)
    rbe3 = [201, "", 9002, 123456]
    for w, gs in sorted(groups.items()):
        rbe3 += [real(w), 123] + gs
    (HERE / "bar_rbe3.bdf").write_text(nastran(masters() + rbe2[:1] + fields("RBE3", rbe3)))
    refs = [f"9002, {TIP_MASTER[0]!r}, {TIP_MASTER[1]!r}, {TIP_MASTER[2]!r}",
            f"9003, {TIP_MASTER[0]!r}, {TIP_MASTER[1]!r}, {TIP_MASTER[2]!r}"]
    ccx = abaqus_mesh(refs) + ["*RIGID BODY, NSET=TIP, REF NODE=9002, ROT NODE=9003", "*BOUNDARY", "ROOT, 1, 3",
                               "*STEP", "*STATIC", "*CLOAD", f"9002, 2, {LOADS['fy']!r}", f"9002, 3, {LOADS['fz']!r}",
                               f"9003, 1, {LOADS['mx']!r}", "*NODE PRINT, NSET=REFS", "U", "*NODE FILE", "U",
                               "*END STEP"]
    (HERE / "bar_rigid.inp").write_text("\n".join(ccx) + "\n")
    tip_cells = [k for k, b in enumerate(bricks(), start=1) if b[1] in TIP]
    coup = abaqus_mesh([f"9001, {ROOT_MASTER[0]!r}, {ROOT_MASTER[1]!r}, {ROOT_MASTER[2]!r}", refs[0]]) + [
        "*ELSET, ELSET=TIPCELLS", ", ".join(map(str, tip_cells)),
        "*SURFACE, NAME=TIPFACE, TYPE=ELEMENT", "TIPCELLS, S4",
        "*KINEMATIC COUPLING, REF NODE=9001", "ROOT, 1, 3",
        "*COUPLING, REF NODE=9002, SURFACE=TIPFACE, CONSTRAINT NAME=TIPDIST", "*DISTRIBUTING", "1, 6"]
    (HERE / "bar_coupling.inp").write_text("\n".join(coup) + "\n")
    if args.run:
        exe = shutil.which("ccx")
        if exe is None:
            sys.exit("ccx is not on PATH")
        subprocess.run([exe, "-i", "bar_rigid"], cwd=HERE, check=True, capture_output=True)
        for junk in ("bar_rigid.cvg", "bar_rigid.sta", "bar_rigid.12d", "spooles.out"):
            (HERE / junk).unlink(missing_ok=True)


if __name__ == "__main__":
    main()
