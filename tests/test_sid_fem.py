"""SIMPACK-style .SID_FEM text: lossless round trip through HDF5, the text conventions (D exponents,
full precision, J 6x1, Oe columns, m1(row, mode, col)), PY_SID-style input, and errors."""

import re

import numpy as np
import pytest

from flexsid.errors import InputError
from flexsid.sid import read_sid_hdf5, write_sid_hdf5
from reducer.reduce import reduce
from flexsid.sid_fem import from_sid_fem, read_sid_fem, to_sid_fem, write_sid_fem


@pytest.fixture(scope="module")
def t7(paper_beam):
    return reduce(paper_beam, "T7", fields=False)


def test_sid_fem_hdf5_sid_fem_round_trip(t7, tmp_path):
    t1 = tmp_path / "t7.SID_FEM"
    write_sid_fem(t7, t1)
    s1 = read_sid_fem(t1)
    write_sid_hdf5(s1, tmp_path / "t7.sid.h5")
    s2 = read_sid_hdf5(tmp_path / "t7.sid.h5")
    text2 = to_sid_fem(s2)
    assert text2 == t1.read_text()
    for name, t in t7.body_objects().items():
        assert np.array_equal(t.M0, getattr(s2, name).M0), name
        assert t.M1 is None or np.array_equal(t.M1, getattr(s2, name).M1), name
    for lb, nd in t7.frames.items():
        for k, t in nd.objects().items():
            u = s2.frames[lb].objects()[k]
            assert np.array_equal(t.M0, u.M0) and (t.M1 is None or np.array_equal(t.M1, u.M1)), (lb, k)
    assert s2.refmod.ielastq == t7.refmod.ielastq and s2.mass == t7.mass
    assert s2.frame_type == "tangent"


def test_number_format_full_precision_D_exponents(t7):
    text = to_sid_fem(t7)
    nums = re.findall(r"=\s?(-?\d\.\d+D[+-]\d+)", text)
    assert nums and all(len(n.lstrip("-").split("D")[0]) == 18 for n in nums)  # 17 significant digits
    assert "E+" not in text and "E-" not in text
    head = text.splitlines()[0]
    assert re.match(r"^\s*3\s+8\s+:No\. nodes, No\. modes:", head)


def test_layout_conventions(t7):
    """J 6x1 (xx, yy, zz, xy, xz, yz); Oe (xx, yy, zz, xy, yz, xz); m1(row, mode, col)."""
    s = read_sid_fem_text(to_sid_fem(t7))
    s.J.M0 = np.array([[1.0, 4.0, 5.0], [4.0, 2.0, 6.0], [5.0, 6.0, 3.0]])
    s.J.structure = 2
    s.J.M1[:] = 0.0
    s.J.M1[1, 2, 6] = s.J.M1[2, 1, 6] = 0.25  # yz of mode 7
    s.Ct.M1[:] = 0.0
    s.Ct.M1[1, 2, 4] = 7.5  # row 2, column 3, mode 5
    s.Oe.M0[:] = 0.0
    s.Oe.M0[0, 4], s.Oe.M0[0, 5] = 0.125, 0.375  # yz, zx columns of mode 1
    text = to_sid_fem(s)
    block = lambda name: text.split(f"\n           {name}\n")[1].split(f"end {name}")[0]  # noqa: E731
    j = dict(re.findall(r"m0\(\s*(\d),\s*1\)\s*=\s?(\S+)", block("J")))
    assert {k: float(v.replace("D", "E")) for k, v in j.items()} == {"1": 1, "2": 2, "3": 3, "4": 4, "5": 5, "6": 6}
    assert re.search(r"m1\(\s*6,\s*7,\s*1\)\s*= 2\.5000000000000000D-01", block("J"))
    assert re.findall(r"m1\(([\d ,]+)\)", block("Ct")) == [" 2, 5, 3"]
    oe = re.findall(r"m0\(\s*1,\s*(\d)\)\s*= (\S+)", block("Oe"))
    assert oe == [("5", "1.2500000000000000D-01"), ("6", "3.7500000000000000D-01")]
    back = from_sid_fem(text)
    assert np.array_equal(back.J.M0, s.J.M0) and np.array_equal(back.Ct.M1, s.Ct.M1)


def read_sid_fem_text(text):
    return from_sid_fem(text, "mem.SID_FEM")


PY_SID_STYLE = """    1   1    :No. nodes, No. modes:File created using PY_SID! Linearized deformations only!
 part
      new modal                                 =
           refmod
                mass                            = 7.84999999999D-01
                nelastq                         =     1
                ielastq (   1)                  = Eigen Mode    1 :        8.360 Hz
           end refmod
           frame
                new node                        =    6022
                     rframe                     =    body ref
                     origin
                          order                 =    1
                          nrow                  =    3
                          ncol                  =    1
                          nq                    =    1
                          nqn                   =    0
                          structure             =    3
                          m0( 1, 1)             = 1.00500000000D+00
                          m1( 2, 1, 1)          =-1.67898308819D+00
                     end origin
                     phi
                          order                 =    0
                          nrow                  =    3
                          ncol                  =    1
                          nq                    =    1
                          nqn                   =    0
                          structure             =    3
                          m0( 2, 1)             =-1.67898308819D+00
                     end phi
                     psi
                          order                 =    0
                          nrow                  =    3
                          ncol                  =    1
                          nq                    =    1
                          nqn                   =    0
                          structure             =    0
                     end psi
                     AP
                          order                 =    1
                          nrow                  =    3
                          ncol                  =    3
                          nq                    =    1
                          nqn                   =    0
                          structure             =    4
                     end AP
                end node
           end frame
"""
BODY = {"mdCM": (3, 1, 1), "J": (6, 1, 1), "Ct": (1, 3, 0), "Cr": (1, 3, 1), "Me": (1, 1, 0), "Gr": (3, 3, 0),
        "Ge": (1, 3, 0), "Oe": (1, 6, 1), "ksigma": (1, 1, 0), "Ke": (1, 1, 0), "De": (1, 1, 0)}


def _py_sid_text(me_structure=4, extra=""):
    out = PY_SID_STYLE
    for name, (r, c, order) in BODY.items():
        st = me_structure if name == "Me" else (1 if name == "Ke" else 0 if name in ("ksigma", "De") else 3)
        out += f"           {name}\n"
        for k, v in (("order", order), ("nrow", r), ("ncol", c), ("nq", 1), ("nqn", 0), ("structure", st)):
            out += f"                          {k:<22}={v:5d}\n"
        if name == "Ke":
            out += "                          m0( 1, 1)             = 2.75894190618D+03\n"
        if name == "J":
            out += "                          m0( 4, 1)             = 1.96250000000D-03\n"
        out += extra if name == "Oe" else ""
        out += f"           end {name}\n"
    return out + "      end modal \n end part \n"


def test_reads_py_sid_style_text():
    s = from_sid_fem(_py_sid_text(), "balken.SID_FEM")
    assert s.mass == pytest.approx(0.784999999999) and list(s.frames) == ["6022"]
    assert s.refmod.ielastq == ["Eigen Mode    1 :        8.360 Hz"]
    nd = s.frames["6022"]
    assert nd.origin.M0[0, 0] == 1.005 and nd.origin.M1[1, 0, 0] == -1.67898308819
    assert np.array_equal(nd.AP.M0, np.eye(3)) and not np.any(nd.psi.M0) and nd.sigma is None
    assert np.array_equal(s.Me.M0, np.eye(1)) and s.Ke.M0[0, 0] == 2758.94190618
    assert s.J.M0[0, 1] == s.J.M0[1, 0] == 1.9625e-3
    assert to_sid_fem(from_sid_fem(to_sid_fem(s))) == to_sid_fem(s)


@pytest.mark.parametrize("edit,fragment", [
    (lambda t: t.replace("= 7.84999999999D-01", "= 7.8x9D-01"), "is not a number"),
    (lambda t: t.replace("    1   1    :No. nodes", "    2   1    :No. nodes"), "header says 2 nodes"),
    (lambda t: t.replace("           Ge\n", "           Gx\n"), "expected one of"),
    (lambda t: t.replace("m0( 1, 1)             = 1.005", "m0( 4, 1)             = 1.005"), "outside 3 x 1"),
    (lambda t: t.split("           mdCM")[0], "unexpected end of file"),
    (lambda t: "garbage\n" + t, "first line"),
])
def test_bad_text_names_file_and_line(tmp_path, edit, fragment):
    p = tmp_path / "bad.SID_FEM"
    p.write_text(edit(_py_sid_text()))
    with pytest.raises(InputError) as e:
        read_sid_fem(p)
    msg = str(e.value)
    assert msg.startswith("bad.SID_FEM: SID_FEM line ") and fragment in msg and "\n" not in msg
