"""Write welib_cantilever.SID_FEM and welib_cantilever.npz with welib's own SID code (run by hand, not by the tests).

    python make_welib_sid_fem.py /path/to/welib-snapshot [output-folder]

welib (github ebranlard/welib, MIT) does not install here; its modules are imported from a snapshot
folder. Its ``welib.FEM.fem_beam`` imports pandas at module level without using it on this path, so a
stand-in module is put in ``sys.modules`` when pandas is missing. The beam (mirrored by
welib_beam.toml): L = 2 m along x, 10 frame3dlin elements, m = 3 kg/m, EIz = 2.1e11 * 1e-8 N m^2
(bending in y), EA = 2.1e11 * 4e-4 N; Iy = Kv = 1e-3 m^4 keep bending in z and torsion above the three
y-bending modes kept. Clamped at x = 0 (welib's applyBC default); welib normalises each mode to a tip
displacement of 1.
"""

import sys
import types
from pathlib import Path

import numpy as np

welib_root = Path(sys.argv[1])
out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(__file__).parent
sys.path.insert(0, str(welib_root))
try:
    import pandas  # noqa: F401
except ImportError:
    sys.modules["pandas"] = types.ModuleType("pandas")
from welib.yams.sid import Beam2SID  # noqa: E402

LENGTH, NODES, MASS_PER_LENGTH, E = 2.0, 11, 3.0, 2.1e11
x = np.zeros((3, NODES))
x[0] = np.linspace(0.0, LENGTH, NODES)
ones = np.ones(NODES)
sid = Beam2SID(x, [0, 1, 2], MASS_PER_LENGTH * ones, 1e-3 * ones, 1e-8 * ones, A=4e-4 * ones, Kv=1e-3 * ones, E=E)

# the text exactly as welib's own test writes it (welib/yams/tests/test_sid.py, writeSID)
(out / "welib_cantilever.SID_FEM").write_text(str(sid).replace("-0.000000", " 0.000000"))

arrays = {"freq": np.asarray(sid.freq[:3]), "mass": np.array(sid.refmod.mass)}
for name in ("mdCM", "J", "Ct", "Cr", "Me", "Gr", "Ge", "Oe", "ksigma", "Ke", "De"):
    t = getattr(sid, name)
    arrays[f"{name}.M0"] = t.M0
    if t.order == 1:
        arrays[f"{name}.M1"] = t.M1  # welib's axes: (row, col, mode)
for i, node in enumerate(sid.frame, start=1):
    for name, t in (("origin", node.origin), ("phi", node.phi), ("psi", node.psi), ("AP", node.APmod)):
        arrays[f"frame/{i}/{name}.M0"] = t.M0
        if t.order == 1:
            arrays[f"frame/{i}/{name}.M1"] = t.M1
np.savez_compressed(out / "welib_cantilever.npz", **arrays)
print("wrote", out / "welib_cantilever.SID_FEM", out / "welib_cantilever.npz")
