"""The sub-commands of ``flexsid``, one module each, with ``add_arguments(parser)`` and ``run(args) -> int``.

flexsid.cli imports every command module to build its parser, so a command module imports only the
standard library, numpy and light flexsid modules at module level; scipy, scikit-fem, meshio, h5py and
the library layers built on them (about 1 s to import) are imported inside ``run``, so that
``flexsid --help`` and a usage error answer in a few tenths of a second. This is the one deliberate exception to module-level
imports in flexsid (besides optional dependencies such as matplotlib and dask).
"""
