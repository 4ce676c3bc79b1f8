"""Write a model file for another FE code's deck: the first step with a foreign model.

``flexsid import DECK -o MODEL.toml [--name NAME]``: reads DECK with its registered reader
(preprocess/decks.py: Abaqus/CalculiX .inp and the other codes installed), and writes a
``family = "mesh"`` model file whose ``[mesh] file`` is DECK (relative to the model file's folder),
with one named node per node set of the deck (``NAME = { set = "SET", interface = "averaging" }``: a
6-DOF node that follows the set's points in the weighted least-squares mean and adds no stiffness,
so the deck's structure stays as it is; sets holding every point are listed as comments), one named node
per rigid or averaging element of the deck on its master (``RBE2_101 = { set = "RBE2_101", interface =
"rigid" }``: the master's position, the deck's tie kind; preprocess/deck_ties.py), for a frame (CBAR /
CBEAM) deck one named node per grid of its SPC / SET1 sets (``{ set = "GRID_6" }``: the grid itself, no
tie), and ``[material]`` only as a comment where the deck carries its own (the deck's is then used;
write the table to override it). The file is loaded back before it is reported: what it says builds.
"""

from __future__ import annotations

import os
import re
from pathlib import Path


def add_arguments(p):
    p.add_argument("deck", help="The deck of another FE code (e.g. an Abaqus / CalculiX .inp).")
    p.add_argument("-o", "--output", metavar="MODEL.toml", required=True, help="The model file to write.")
    p.add_argument("--name", help="The model's name (default: the deck's file name).")


def _label(name: str) -> str:
    """A node label from a set name: letters, digits, _ and - kept, the rest _ (lower case)."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", name).lower() or "set"


def model_text(deck: Path, out: Path, summary, reader: str, name: str) -> str:
    """The model file's text for ``deck`` (described by ``summary``) written to ``out``."""
    try:
        rel = os.path.relpath(deck.resolve(), out.resolve().parent)
    except ValueError:  # another drive (Windows)
        rel = str(deck.resolve())
    if rel.startswith(".."):  # not below the model file's folder: the absolute path reads better
        rel = str(deck.resolve())
    kinds = ", ".join(f"{n} {t}" for t, n in sorted(summary.elements.items()))
    ties = list(getattr(summary, "ties", None) or [])
    grid_nodes = getattr(summary, "grid_nodes", None)
    lines = [f"# Written by flexsid import from the {reader} deck {deck.name}: {summary.points} points, {kinds}."]
    if grid_nodes is not None:
        lines += ["# Named nodes: the grids of the deck's SPC and SET1 sets, each the frame node itself with its",
                  '# six DOFs (no tie); any grid a bar uses can be named, { set = "GRID_<id>" }.']
    else:
        lines += ["# Named nodes: one per node set of the deck, each a 6-DOF node tied to the set's points by an",
                  '# averaging tie (it adds no stiffness); write `interface = "rigid"` where the face should move',
                  "# rigidly (a clamped root face), and drop the nodes you do not need."]
    if ties:
        lines += ["# The deck's rigid and averaging elements are named nodes on their masters (the master's",
                  "# position, the deck's tie kind); they are part of the deck's mechanics and stay in the model",
                  "# under their own names where this file drops them."]
    lines += ["", "[model]", f"name = {_toml(name)}", 'family = "mesh"',
             f"description = {_toml(f'{reader} deck {deck.name}')}", "", "[mesh]", f"file = {_toml(rel)}", ""]
    if summary.material:
        lines += [f"# [material]: the deck's ({summary.material}); a [material] table here overrides it", ""]
    else:
        lines += ["[material]  # the deck has no usable material: give it here",
                  "youngs_modulus = 2.1e11  # Pa", "poisson_ratio = 0.3", "density = 7850.0  # kg/m^3", ""]
    lines.append("[nodes]")
    used: set[str] = set()

    def fresh(label: str) -> str:
        while label in used:
            label += "_"
        used.add(label)
        return label

    for t in ties:
        x, y, z = (float(v) for v in t.position)
        lines.append(f'{_toml(fresh(_label(t.name)))} = {{ set = {_toml(t.name)}, interface = "{t.kind}" }}  '
                     f"# {t.source} (line {t.line}): master {t.master} at [{x:.6g}, {y:.6g}, {z:.6g}] m, "
                     f"{t.dependents.size} points" + (", the deck's weights" if t.weights is not None else ""))
    if grid_nodes is not None:
        for label, set_name, comment, commented in grid_nodes:
            entry = f"{_toml(label)} = {{ set = {_toml(set_name)} }}  # {comment}"
            lines.append("# " + entry if commented else (entry.replace(_toml(label), _toml(fresh(label)), 1)))
        if not grid_nodes:
            lines.append('# the deck has no SPC or SET1 sets: name grids, e.g. tip = { set = "GRID_6" }')
        return "\n".join(lines) + "\n"
    every = getattr(summary, "mesh_points", None) or summary.points
    for set_name, count in sorted(summary.node_sets.items()):
        label = _label(set_name)
        while label in used:
            label += "_"
        used.add(label)
        entry = f'{_toml(label)} = {{ set = {_toml(set_name)}, interface = "averaging" }}  # {count} points'
        if count == 0:
            entry += " (no point of an element: a set of master nodes)"
        lines.append(("# " + entry + " (every point of the deck)") if count >= every else
                     ("# " + entry) if count == 0 else entry)
    if not summary.node_sets and not ties:
        lines.append("# the deck has no node sets: name nodes by plane, box or xyz (docs/spatial-models.md)")
    return "\n".join(lines) + "\n"


def _toml(s: str) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def run(args) -> int:
    from flexsid import console
    from flexsid.atomic import write_text
    from flexsid.console import say
    from flexsid.errors import InputError
    from preprocess.decks import deck_reader_for, deck_readers
    from preprocess.model_file import load_model

    deck = Path(args.deck)
    if not deck.is_file():
        raise InputError("deck not found (or not a file)", file=str(deck))
    reader = deck_reader_for(deck)
    if reader is None or reader.describe is None:
        known = ", ".join(f"{r.name} ({' '.join(r.suffixes)})" for r in deck_readers() if r.describe is not None)
        raise InputError(f"is not a deck flexsid imports; it reads {known}", file=str(deck))
    summary = reader.describe(deck)
    out = Path(args.output)
    text = model_text(deck, out, summary, reader.name, args.name or deck.stem)
    write_text(out, text)
    model = load_model(str(out))  # what the file says builds
    say(f"{out}: {model.name}: {model.family}, {model.ndof} DOFs, mass {model.mass:.6g} kg; "
        f"named nodes {', '.join(model.named_nodes) or 'none'}")
    console.wrote(out, "model file")
    return 0
