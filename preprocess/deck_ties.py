"""Ties a deck declares, as named nodes of the solid model built from it.

A deck's rigid and averaging elements (Nastran RBE2 and RBE3; Abaqus / CalculiX ``*RIGID BODY``,
``*KINEMATIC COUPLING``, ``*COUPLING`` with ``*KINEMATIC`` or ``*DISTRIBUTING``) join a master node
(the RBE2's GN, the RBE3's REFGRID, the REF NODE) to dependent mesh points. Each becomes a
:class:`DeckTie`: a 6-DOF named node at the master's position [m, the deck's frame] tied by
:mod:`preprocess.interface3d` (``rigid``: RBE2, ``*RIGID BODY``, ``*KINEMATIC``; ``averaging``:
RBE3, ``*DISTRIBUTING``) to the dependent points. The master itself is no mesh point (a node no
element uses is dropped from the mesh), so it adds no free DOF to K: its 6 DOFs are the named
node's, fixed by the tie.

A deck's ties are part of its mechanics, so every one is a named node of the model, labelled with
the tie's name (``RBE2_101``, ``RIGID_9001``, ...) unless the model file names a node on it
(``NAME = { set = "RBE2_101" }``: the master's position and the deck's tie kind unless the node
says ``xyz`` or ``interface``). The tie's name is also a point set of the mesh (its dependent
points). docs/decks.md ("Rigid and averaging elements") states the cards and the rules.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexsid.errors import InputError

from .decks import DeckSummary


@dataclass
class DeckTie:
    """One tie of a deck: ``name`` (the named node's default label and its point set), ``kind``
    ("rigid" or "averaging"), the master's deck id ``master`` and ``position`` (3,) [m], the
    dependent points ``dependents`` (sorted deck point indices), ``weights`` (one per dependent,
    or None: flexsid's averaging weights, the points' shares of the face area), ``source`` (the card
    or keyword, for messages) and its ``line``."""

    name: str
    kind: str
    master: int
    position: np.ndarray
    dependents: np.ndarray
    weights: np.ndarray | None
    source: str
    line: int


@dataclass
class TiedDeckSummary(DeckSummary):
    """A :class:`preprocess.decks.DeckSummary` with the deck's ties (``ties``: [DeckTie]) and, for a
    frame deck, its named grids (``grid_nodes``: [(label, set, comment, commented out)]; None for a
    solid deck)."""

    ties: list = field(default_factory=list)
    grid_nodes: list | None = None
    mesh_points: int | None = None  # points some element uses (a master node is none of them)


def finish_ties(ties: list[DeckTie], sets: dict, used: np.ndarray, ids: np.ndarray, file: str,
                what: str = "grid") -> dict[str, np.ndarray]:
    """Check the deck's ties and return their point sets {name: point indices}.

    ``sets``: the deck's own point sets (a tie's name must not be one of them); ``used`` (n,) bool:
    the points some element uses; ``ids``: the deck's ids of the points. A dependent that no element
    uses, a master with two ties, an averaging master that is a mesh point are refused; a rigid
    master that is a mesh point is tied too (its offset is zero: it moves with the master)."""
    seen: dict[int, DeckTie] = {}
    upper = {k.upper() for k in sets}
    out = {}
    for t in ties:
        if t.name.upper() in upper or t.name in out:
            raise InputError(f"line {t.line}: {t.source}: its name {t.name} is also a set of the deck; rename the "
                             "set", file=file)
        if t.master in seen:
            o = seen[t.master]
            raise InputError(f"line {t.line}: {t.source}: {what} {t.master} is already the master of {o.source} "
                             f"(line {o.line}); give one tie per master node", file=file)
        seen[t.master] = t
        free = t.dependents[~used[t.dependents]]
        if free.size:
            raise InputError(f"line {t.line}: {t.source}: dependent {what} {int(ids[free[0]])} belongs to no solid "
                             "element (ties to ties are not modelled)", file=file)
        m = np.flatnonzero(ids == t.master)
        if m.size and used[m[0]]:
            if t.kind == "averaging":
                raise InputError(f"line {t.line}: {t.source}: master {what} {t.master} is a node of a solid element; "
                                 "an averaging master must be a node of its own", file=file)
            if t.weights is None and m[0] not in t.dependents:
                t.dependents = np.union1d(t.dependents, m[:1])
        out[t.name] = t.dependents
    return out


def node_specs(nodes: list, ties: list[DeckTie], file: str | None) -> tuple[list, dict[str, DeckTie]]:
    """The model file's named nodes completed by the deck's ties, and {label: DeckTie} of the
    nodes on ties. A node naming a tie's set takes the master's position and the tie's kind where it
    gives no ``xyz`` or ``interface``; every other tie is a node of its own, labelled by its name."""
    from .model_file import NodeSpec

    by_name = {t.name.upper(): t for t in ties}
    out, on_tie = [], {}
    for ns in nodes:
        t = by_name.pop(ns.set.upper(), None) if ns.set is not None else None
        if t is not None:
            ns.set = t.name
            if ns.xyz is None:
                ns.xyz = tuple(float(v) for v in t.position)
            if ns.interface is None:
                ns.interface = t.kind
            on_tie[ns.label] = t
        out.append(ns)
    labels = {ns.label for ns in nodes}
    for t in by_name.values():
        if t.name in labels:
            raise InputError(f"is the label of the deck's {t.source} (line {t.line}), which this node does not "
                             f"name; give it set = \"{t.name}\" or another label", file=file, field=f"nodes.{t.name}")
        out.append(NodeSpec(label=t.name, set=t.name, interface=t.kind, xyz=tuple(float(v) for v in t.position)))
        on_tie[t.name] = t
    return out, on_tie


def apply_weights(model, on_tie: dict[str, DeckTie], file: str | None) -> None:
    """Give the averaging ties of ``on_tie`` the deck's weights (RBE3 WTi, a node surface's weights)
    and rebuild the model's tie rows (:func:`preprocess.interface3d.tie_rows_3d`)."""
    from .constraints import stack
    from .interface3d import check_tie_3d, tie_rows_3d

    ties = model.fe.ties
    changed = False
    for label, t in on_tie.items():
        tie = ties[label]
        if t.weights is None or tie.kind != "averaging":
            continue
        if tie.nodes.size != t.weights.size:  # the points of the set are the dependents, compacted in order
            raise RuntimeError(f"tie {label}: {tie.nodes.size} points, {t.weights.size} weights")
        tie.weights = t.weights / t.weights.sum()
        check_tie_3d(tie, file=file, field=f"nodes.{label}")
        changed = True
    if not changed:
        return
    rows = [tie_rows_3d(ties[label], nn.dofs, 3 * ties[label].nodes[:, None] + np.arange(3), model.ndof)
            for label, nn in model.named_nodes.items()]
    model.constraints = stack(*rows, n=model.ndof)


def describe_ties(ties: list[DeckTie], ids: np.ndarray, what: str = "grid") -> list[dict]:
    """JSON-ready records of the ties (``meta["deck_ties"]``)."""
    return [{"name": t.name, "tie": t.kind, "source": t.source, "line": t.line, f"master_{what}": int(t.master),
             "position_m": [float(v) for v in t.position], "dependents": int(t.dependents.size),
             "weights": "deck" if t.weights is not None else "face area"} for t in ties]


__all__ = ["DeckTie", "TiedDeckSummary", "finish_ties", "node_specs", "apply_weights", "describe_ties"]
