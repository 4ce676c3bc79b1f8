"""Mode shapes of a SID file to VTU (ParaView): :func:`write_sid_vtu` (and ``sid_point_data``) of
:mod:`flexsid.vtu`, the one VTU writer, under the reducer's name that callers import."""

from __future__ import annotations

from flexsid.vtu import sid_point_data, write_sid_vtu

__all__ = ["sid_point_data", "write_sid_vtu"]
