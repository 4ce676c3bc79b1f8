"""The format ``vtu`` (write only): the SID's mesh with every mode's full-field shapes as point
data, for ParaView. The writer is :func:`flexsid.vtu.write_sid_vtu`; this module registers it."""

from __future__ import annotations

from pathlib import Path

from .sid import SID, register_format


def write_sid_vtu(sid: SID, path) -> Path:
    """Write the mode shapes of ``sid`` to ``path`` (.vtu); a SID without mesh and fields is refused."""
    # imported here: flexsid.vtu imports meshio (about 0.4 s), and every reader of a SID (mbs, info)
    # loads this registry without ever writing VTU
    from .vtu import write_sid_vtu as write

    return write(sid, path)


register_format("vtu", (".vtu",), writer=write_sid_vtu,
                description="VTU (ParaView): the mesh and the mode shapes as point fields, no SID objects")
