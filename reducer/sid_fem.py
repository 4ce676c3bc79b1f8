"""Moved to :mod:`flexsid.sid_fem` (the SID_FEM format belongs to the SID contract, which mbs reads)."""

from flexsid.sid_fem import from_sid_fem, read_sid_fem, to_sid_fem, write_sid_fem  # noqa: F401
