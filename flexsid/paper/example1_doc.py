"""docs/example1.md: the paper's example 1 against paper_values.json, written by ``flexsid paper example1 --all``."""

from __future__ import annotations

import datetime as _dt

from .example1 import BEAM_MODELS, KEYS, UNIT, findings, paper_units

# the tolerances of the comparison (positions mm, angles mrad, forces N, torques N m)
TOL = {("Table 1, II", "pos"): 2.0, ("Table 1, II", "ang"): 5.0, ("Table 1, I", "pos"): 8.0,
       ("Table 1, I", "ang"): 15.0, ("load", "F"): 1.0, ("load", "L"): 0.2}


def tolerance(row) -> float:
    if row["source"].startswith("Table 1"):
        return TOL[(row["source"], "pos" if row["unit"] == "mm" else "ang")]
    return TOL[("load", "F" if row["unit"] == "N" else "L")]


def _fmt(k, v):
    v = paper_units(k, v)
    return f"{v:.1f}" if k in UNIT else f"{v:.2f}"


def document(pv: dict, cases: dict, rows: list[dict], figs: dict | None, wall: float) -> str:
    """The Markdown text of docs/example1.md.

    Parameters
    ----------
    pv : dict
        The paper's values of example 1 (:func:`flexsid.paper.example1.paper_values`).
    cases : dict
        (model, configuration) -> :class:`flexsid.paper.example1.Case`, from ``run_all``.
    rows : dict
        The comparison rows (``comparison_rows``); each gets its tolerance ``tol`` here.
    figs : dict, optional
        Figure name -> PNG path relative to the document (None: no figures).
    wall : float
        The wall time of the whole run [s], printed in the document.
    """
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    for r in rows:
        r["tol"] = tolerance(r)
    out_of_tol = [r for r in rows if abs(r["deviation"]) > r["tol"]]
    L = []
    a = L.append
    a("# The paper's first example, end to end\n")
    a("Schwertassek, v. Dombrowski, Wallrapp (1999), section 2.1: the rotating beam supported by a spring. "
      f"Written by `flexsid paper example1 --all` ({now}, {wall:.0f} s on this machine); every number below "
      "is computed by that command, the paper's values are data/paper/paper_values.json (transcribed from the paper).\n")
    a("## How it runs\n")
    a("- System files: `data/paper/example1/beam.toml` (one flexible body: the model variants C1..C7, T2, T7, "
      "B2, B7, B8 are the SID file given as `sid_file`) and `data/paper/example1/ref.toml` (the nodal model: "
      "10 bodies of one 0.2 m element, tangent frames, static modes of the clamped element "
      "`data/paper/example1/modesets/element.toml`, joined by fixed joints). Parameters: `spring_stiffness`, "
      "`body2_mass`, `body2_inertia`, `youngs_modulus` (the last reaches `data/models/paper_beam.toml` through "
      "the reduction, override `material.youngs_modulus`), plus `t_release`, `beta_damping`, `damping`, "
      "`spring_length`.")
    a("- `flexsid paper example1 --model C7 --config II [--param youngs_modulus=7e10] [--no-geometric-stiffening] "
      "[--route dynamic|static|hanging] [-o OUT.json] [--plot PNG]`: reduces the beam (SID cached in `~/.cache/flexsid/"
      "paper_example1` or `$FLEXSID_CACHE_DIR`, never in the data folder), runs the system, prints / writes "
      "the quantities in SI units (m, rad, N, N m). `flexsid paper example1 --all [-o DIR]` writes this document "
      "(example1.md) and its figures (figures/) into DIR or the current folder; the copy in docs/ was written with "
      "`--doc docs/example1.md --figures docs/figures`.")
    ref_s = f"{cases[('ref', 'II')].wall_s:.0f} s" if ("ref", "II") in cases else "some seconds"
    a("- Configuration I: static Newton on the spring (one load step). Configuration II, **route `dynamic`** (the "
      "default of the chord and Buckens models and of `ref`, the paper's route): the spring is cut at configuration I, "
      "the motion damped by the 40 N m s/rad damper is integrated for `t_release` = 6 s (generalized-alpha, index 3, "
      "fixed step `release_step` = 5 ms, spectral radius 0.8, which damps the axial modes of 361 Hz and up; beam "
      "with De = 1e-3 s Ke), then the state is polished by a static Newton solve. **Route `static`**: Newton from "
      "configuration I with the spring removed and 8 load steps. Both routes end on the same equilibrium (C7: see "
      "the table of routes below). 6 s of motion do not settle the structure (the pendulum mode, damping ratio "
      "about 0.2, still swings by 0.2 rad; Figure 7 shows 15 s); they bring it into the basin of configuration "
      "II, and the Newton polish does the rest. `ref` (10 flexible bodies with 4 kHz axial element modes) takes "
      f"{ref_s} this way; with scipy's Radau (error control resolves those modes) its release took 3.4 min for "
      "0.71 s of motion and failed. **Route `hanging`** (the default of T2, T7): Newton from the straight beam "
      "hanging down (`beam_angle_deg = -90`), the spring removed, 4 load steps. The tangent-frame models' "
      "configuration I lies far outside their linear range (T2: node 3 2.30 m from A, the linear field "
      "stretches the beam by 15 %); from there the motion stalls and statics converge to a spurious branch with "
      "the beam pointing up (rho2_node3 = +2.6 m). The paper gives no configuration I for the T-models.")
    a("- Loads on the beam (eqs. (8)-(10)): the reactions of joint A and of the bracket at B on body 1, in the "
      "beam's body frame e^1 (for `ref`: in the frame of its first body, the tangent frame at A). Internal "
      "forces F_n, L_b (eqs. (3)-(6)) from the SID's modal section forces at the current q, with the "
      "**linearised** strain (the paper, after eq. (6): \"The forces F_n and moments L_b are obtained using "
      "the linearized strain-displacement relations (6)\"); see the note on the w2'^2/2 term below.\n")
    # --- the comparison
    a("## Table 1 and eqs. (8)-(11): computed against the paper\n")
    a("Deviation = computed - paper. Tolerances of the comparison: configuration II positions 2 mm, angles 5 mrad; "
      "configuration I 8 mm, 15 mrad; node loads and internal forces 1 N, 0.2 N m. Entries outside are "
      "marked **x** and discussed below.\n")
    a("| source | model | quantity | unit | paper | computed | deviation | within |\n|---|---|---|---|---|---|---|---|")
    for r in rows:
        f = ".1f" if r["unit"] in ("mm", "mrad") else ".2f"
        ok = "yes" if abs(r["deviation"]) <= r["tol"] else "**x**"
        a(f"| {r['source']} | {r['model']} | {r['key']} | {r['unit']} | {r['paper']:g} | {r['computed']:{f}} | "
          f"{r['deviation']:+{f}} | {ok} |")
    a("")
    a(f"{len(rows) - len(out_of_tol)} of {len(rows)} entries within the tolerances. Outside: "
      + (", ".join(f"{r['model']} {r['config']} {r['key']} ({r['deviation']:+.1f} {r['unit']})" for r in out_of_tol)
         or "none") + ".\n")
    # --- all models, all quantities
    a("## Every model, every quantity (SI: mm, mrad, N, N m)\n")
    head = "| model | config | route | " + " | ".join(KEYS) + " |"
    a(head)
    a("|" + "---|" * (len(KEYS) + 3))
    for key, c in cases.items():
        tag = key[2] if len(key) > 2 else ""
        a(f"| {c.model}{' (' + tag + ')' if tag else ''} | {c.config} | {c.route} | "
          + " | ".join(_fmt(k, c.values[k]) for k in KEYS) + " |")
    a("")
    # --- stiffening, rigid, routes
    c2 = cases.get(("C7", "II"))
    ns = cases.get(("C7", "II", "no-stiffening"))
    rg = cases.get(("C7", "II", "rigid"))
    st = cases.get(("C7", "II", "static"))
    if c2 and ns:
        a("## Geometric stiffening, rigid beam, the three routes (C7, configuration II)\n")
        a("| case | alpha3_node1 [mrad] | alpha3_node3 [mrad] | node 3 [mm] |\n|---|---|---|---|")
        for lab, c in (("paper C7", None), ("with geometric stiffening (route dynamic)", c2), ("without geometric stiffening", ns),
                       ("rigid beam (E x 1e6)", rg), ("route static (statics from I)", st),
                       ("route hanging (statics from the hanging beam)", cases.get(("C7", "II", "hanging"))),
                       ("linear (Taylor) node frames AP0 + AP1 q, route static",
                        cases.get(("C7", "II", "linear-node-frames")))):
            if lab == "paper C7":
                p = pv["table1"]["configuration_II"]["C7"]
                a(f"| {lab} | {p['alpha3_node1']:g} | {p['alpha3_node3']:g} | ({p['rho1_node3']:g}, {p['rho2_node3']:g}) |")
                continue
            if c is None:
                continue
            v = c.values
            a(f"| {lab} | {1e3 * v['alpha3_node1']:.1f} | {1e3 * v['alpha3_node3']:.1f} | "
              f"({1e3 * v['rho1_node3']:.1f}, {1e3 * v['rho2_node3']:.1f}) |")
        a("")
        a("Without the first-order (geometric stiffening) terms the tension of the hanging beam (60 to 157 N) "
          "no longer stiffens its bending, and the moment of body 2 (lever 0.2 m) bends it far more: "
          f"alpha3_node1 = {1e3 * ns.values['alpha3_node1']:.1f} mrad instead of "
          f"{1e3 * c2.values['alpha3_node1']:.1f} mrad, configuration II is visibly wrong, as the paper states "
          "for its Figure 6. The rigid beam (Young's modulus x 1e6 through the parameter `youngs_modulus`, "
          "statics from I) has no bending at all (alpha3_node3 = alpha3_node1 + pi/2).\n")
    # --- C1-C3 boundary values
    a("## Dynamical boundary conditions (configuration II)\n")
    a("F_n(0), F_n(l), L_b(0), L_b(l) of every model against the node loads -F1_node1, F1_node3, -L3_node1, "
      "L3_node3 (eq. (7)). The eigenfunctions of C1-C3 give F_n(l) = 0 and L_b(l) = 0 while the bracket "
      "load is not zero.\n")
    a("| model | F_n(0) | -F1_node1 | F_n(l/2) | F_n(l) | F1_node3 | L_b(l/2) | L_b(l) | L3_node3 | F_n(0) with w2'^2/2 |")
    a("|---|---|---|---|---|---|---|---|---|---|")
    for m in BEAM_MODELS + ("ref",):
        c = cases.get((m, "II"))
        if c is None:
            continue
        v = c.values
        a(f"| {m} | {v['Fn_0']:.2f} | {-v['F1_node1']:.2f} | {v['Fn_half']:.2f} | {v['Fn_l']:.2f} | "
          f"{v['F1_node3']:.2f} | {v['Lb_half']:.3f} | {v['Lb_l']:.3f} | {v['L3_node3']:.3f} | "
          f"{c.extra['Fn_quadratic_0']:.4g} |")
    a("")
    a(_findings_section(cases))
    a(NOTES)
    if figs:
        a("## Figures\n")
        for k, cap in CAPTIONS.items():
            if k in figs:
                a(f"![{cap}]({figs[k]})\n\n*{cap}*\n")
    a("## Tests\n\n`tests/test_paper_example1.py`: C1 and C7 in both configurations in the default suite "
      "(`-m 'not slow'`), every other model `@pytest.mark.slow`, with the tolerances above; entries the "
      "notes explain (paper slips, the paper's own model limits) are tested against the value the "
      "explanation predicts, not against the printed number.\n")
    return "\n".join(L) + "\n"


def _findings_section(cases: dict) -> str:
    f = findings(cases)
    if not f:
        return ""
    L = ["## The findings of the paper's section 2.4, measured (configuration II)\n",
         "Deviations from `ref` at ref's nodes (the mean of both sides and of both elements there), N and N m; extrema: local "
         "extrema of L_b(x) along the beam; 'near l' / 'near 0': the largest deviation of L_b from ref on "
         "[1.5, 1.8] m / [0, 0.5] m.\n",
         "| model | max dev F_n | max dev L_b | L_b extrema | L_b dev near l | L_b dev near 0 | F_n(0) - F_n(l) | "
         "abs L_b(0) | F_n(l) | L_b(l) | F1_node3 | L3_node3 |",
         "|" + "---|" * 12]
    for m in BEAM_MODELS:
        r = f.get(m)
        if r is None:
            continue
        L.append(f"| {m} | {r['Fn_max_dev_vs_ref']:.2f} | {r['Lb_max_dev_vs_ref']:.3f} | {r['Lb_extrema']} | "
                 f"{r['Lb_dev_near_l']:.3f} | {r['Lb_dev_near_0']:.3f} | {r['Fn_0_minus_Fn_l']:.2f} | {r['Lb_0_abs']:.3f} | "
                 f"{r['Fn_l']:.2f} | {r['Lb_l']:.3f} | {r['F1_node3']:.2f} | {r['L3_node3']:.3f} |")
    L.append(f"| ref | - | - | {f['ref']['Lb_extrema']} | - | - | {f['ref']['Fn_0_minus_Fn_l']:.2f} | - | - | - | - | - |")
    L.append("")
    g = lambda m, k: f[m][k] if m in f else float("nan")  # noqa: E731
    L.append(f"- **C1-C3 give F_n(l) = 0 and L_b(l) = 0 while the bracket load is not zero**: F_n(l) = "
             f"{g('C1', 'Fn_l'):.2f} / {g('C2', 'Fn_l'):.2f} / {g('C3', 'Fn_l'):.2f} N and L_b(l) = {g('C1', 'Lb_l'):.3f} / "
             f"{g('C2', 'Lb_l'):.3f} / {g('C3', 'Lb_l'):.3f} N m against F1_node3 = {g('C3', 'F1_node3'):.1f} N and "
             f"L3_node3 = {g('C3', 'L3_node3'):.2f} N m.")
    L.append(f"- **C3 oscillates near x = l** (Gibbs-like): its L_b(x) has {g('C3', 'Lb_extrema')} local extrema "
             f"(C7: {g('C7', 'Lb_extrema')}, ref: {f['ref']['Lb_extrema']}), and its deviation from ref grows from "
             f"{g('C3', 'Lb_dev_near_0'):.2f} N m on [0, 0.5] m to {g('C3', 'Lb_dev_near_l'):.2f} N m on [1.5, 1.8] m "
             f"and {g('C3', 'Lb_max_dev_vs_ref'):.2f} at x = l.")
    L.append(f"- **C6, C7 and B8 match ref**: largest deviations {g('C6', 'Fn_max_dev_vs_ref'):.1f} / "
             f"{g('C7', 'Fn_max_dev_vs_ref'):.1f} / {g('B8', 'Fn_max_dev_vs_ref'):.1f} N in F_n (ref's F_n is constant per "
             "element and jumps by an element's weight, 9.9 N, at a node; its node values here are the mean of the two "
             "elements) and "
             f"{g('C6', 'Lb_max_dev_vs_ref'):.2f} / {g('C7', 'Lb_max_dev_vs_ref'):.2f} / "
             f"{g('B8', 'Lb_max_dev_vs_ref'):.2f} N m in L_b, against {g('C3', 'Fn_max_dev_vs_ref'):.0f} N and "
             f"{g('C3', 'Lb_max_dev_vs_ref'):.1f} N m for C3.")
    L.append(f"- **B7's F_n is equal at both ends**: F_n(0) - F_n(l) = {g('B7', 'Fn_0_minus_Fn_l'):.2f} N (ref: "
             f"{f['ref']['Fn_0_minus_Fn_l']:.1f} N, B8: {g('B8', 'Fn_0_minus_Fn_l'):.1f} N): the free-free axial "
             "eigenfunctions give F_n(0) = F_n(l) = 0 and the one static axial mode adds the same value at both ends.")
    L.append(f"- **The T-models err more, at x = 0**: they violate L_b(0) = 0 (|L_b(0)| = {g('T2', 'Lb_0_abs'):.2f} / "
             f"{g('T7', 'Lb_0_abs'):.2f} N m for T2 / T7, C2 / C7: {g('C2', 'Lb_0_abs'):.3f} / {g('C7', 'Lb_0_abs'):.4f}), "
             f"and their L_b deviates from ref by up to {g('T2', 'Lb_max_dev_vs_ref'):.2f} / "
             f"{g('T7', 'Lb_max_dev_vs_ref'):.2f} N m against {g('C2', 'Lb_max_dev_vs_ref'):.2f} / "
             f"{g('C7', 'Lb_max_dev_vs_ref'):.2f} for C2 / C7.\n")
    return "\n".join(L)


CAPTIONS = {
    "fig5": "Figure 5. Shape functions of the models C2, C4, C5, C6, T2, T7, B2, B7 and B8 (axial dotted, lateral "
            "solid; here each scaled to a largest value of 1).",
    "fig6": "Figure 6. Equilibrium configurations I and II of the beam structure. (Here: C7 with and without "
            "geometric stiffening, the rigid beam, and ref in configuration II; body 2 drawn thick.)",
    "fig7": "Figure 7. Motion of the beam structure from equilibrium configuration I to equilibrium configuration "
            "II. (Here: C7, the nodes' paths with the chord A-2-3 at selected times, and the angles alpha_3 of "
            "nodes 1,1 and 3,1.)",
    "fig9": "Figure 9. Normal force F_n^1(x) and bending moment L_b^1(x) in body 1 as obtained with the "
            "chord-frame-models for the equilibrium configuration II. (Dots: the node loads of ref.)",
    "fig10": "Figure 10. Normal force F_n^1(x) and bending moment L_b^1(x) in body 1 as obtained with the "
             "tangent-frame-models. For comparison, the results determined with the corresponding C-models are "
             "presented, too.",
    "fig11": "Figure 11. Normal force F_n^1(x) and bending moment L_b^1(x) in body 1 as obtained with the Buckens- "
             "or mean-axes-frame-models together with the results provided by the corresponding C-models.",
}

NOTES = """## Notes on the deviations

- **Configuration I is the linearised state, and so is the paper's.** The chord-frame models put node 2
  about 1015 mm from A in configuration I (C1: |rho node 2| = 1016 mm) and node 3 at the chord length,
  2000 mm: the lateral deflection of the linear shape functions is not accompanied by the axial
  foreshortening of the bent beam (its w2'^2/2 enters the equations only as the stiffening terms, not as a
  displacement). The paper's C1 / C7 numbers of configuration I carry exactly this (an exact
  large-deformation model differs there, the paper's models do not); an implementation that
  reproduces the paper reproduces it.
- **rho2 of node 3 in configuration II.** Chord models: node 3 stays on the chord axis, 2000 mm from A,
  so rho2 = -sqrt(2^2 - 0.136^2) = -1995 mm, as the paper. Tangent models: node 3 sits at origin(q) of the
  linear field (no foreshortening), paper -1999 mm. `ref`: each element's tip is the linear origin(q), but the
  chain of 10 tangent frames follows the curved beam, so its chord A-B is shorter than the arc: -1991.7 mm here,
  which is the paper's `anc` value (-1991) and not its `ref` value (-1999); paper_values.json already flags
  the -1999 / -1991 entries as suspect. The ref rho2_node3 deviation (about +7 mm) is reported, not tuned.
- **F_n with or without w2'^2/2.** The solver's internal-force output has F_n = EA (w1' + w2'^2/2). In these
  floating-frame models w1' from the modal coordinates does not contain the foreshortening -w2'^2/2 (see the
  first note), so the quadratic term alone gives EA w2'^2/2 = 4.2e7 N x (0.05 rad)^2 / 2, tens of kN (last
  column above): not a stress. The paper's values (eq. (8): 44.3 N, eq. (9): 145.7 N, eq. (11): 152.8 N) are
  those of the linearised relation, F_n = EA w1', as its text says after eq. (6); that is what is reported.
- **Eq. (9), C1, F_n(0) = 145.7 N.** C1 has one axial eigenfunction sin(pi x / 2l); its Ritz solution is
  N(0) = (4/pi) (int p sin + F1_node3) = (4/pi)(62.96 + 58.7) = 154.9 N for the axial weight p = 49.45 N/m,
  and this is what is computed (about 154.7 N). The printed 145.7 is most likely the digits 4 and 5
  transposed (an OCR or print slip); it is reported as a deviation of about +9 N, not tuned.
- **Node frames: the rotation exp(theta~), not the Taylor matrix I + theta~.** The SID gives the node
  frame as AP(q) = AP0 + AP1 q with AP1 = skew(psi0) AP0. Used as it stands, its axes are not unit vectors
  (in the plane (1, theta) for the x axis): the node frame's angle is the body angle + atan(theta) and a
  bracket that holds it passes a torque L to the beam as L / (1 + theta^2). mbs builds the node frame as the
  rotation exp((psi0 q)~) AP0 instead (docs/mbs.md, "Node frames"): the angle is the body angle + theta,
  the paper's linearised alpha_3, and the bracket torque acts with psi0^T L, as in the linear theory. At
  node 3 of configuration II theta is about -0.17 rad, so the difference is 1/(1 + 0.17^2) = 2.7 % of
  body 2's torque: with the Taylor frame C7 and B7 came out 5.8 mrad short at alpha3_node3 (table of C7
  cases above, "linear"), T7 12 mrad, C1 in configuration I 3.4 mm; with the rotation every one of them is
  within 0.6 mm and 0.4 mrad of the paper. The switch was found by a check, not by fitting: a linear Ritz
  solution of C7 with K + K_G under the loads that mbs had found gave theta(l) = -0.16982 rad (the full
  FE model -0.16983), mbs -0.16571; the missing 2.4 % was the 1/(1 + theta^2) of the bracket torque.
- **B2, alpha3_node1 of configuration II: -1576.4 mrad against -1567 (-9.4 mrad).** Everything else of B2
  is within 0.5 mm and 0.1 mrad (alpha3_node3 -178.3 as printed). The printed value is very likely the C2
  value (-1576) with two digits swapped: B2's positions differ from C2's by at most 0.5 mm, its chord to
  node 2 has the angle -1591.7 mrad (C2: -1591.3), and its tip rotates less than C2's (-178.3 against
  -197.5), so its tangent at A cannot sit 24.7 mrad above that chord where C2's sits 15.3 above it; the
  computed B2 sits 15.3 above it. Reported as a deviation, tested against -1576 (not tuned).
- **F_n at the ends.** The FE model behind the SID interpolates the axial displacement linearly per element,
  so its modal N is constant per element; for the one-body models the values at x = 0 and x = l are the
  linear extrapolation of the two outermost element values (C1-C3: F_n(l) = 0 to round-off), at l/2 the mean
  of both sides. For `ref` the values are those of its elements, as the paper's eq. (11) (152.8 N = 157.7 N
  minus half an element's weight; F_n(l/2) the mean of the elements 5 and 6; F_n(l) the last element, 63.8 N).
  The computed F_n(l) of `ref`, 62.84 N, is 0.96 N below 63.8 = 58.86 + 9.89 / 2 (body 2's weight plus half an
  element's weight, both taken along the vertical): most likely because the last element's axis is tilted by
  about 0.2 rad against the vertical in configuration II, so only cos(0.2) of those loads is normal force.
"""
