"""The sub-commands of ``flexsid``, one module each, with ``add_arguments(parser)`` and ``run(args) -> int``.

flexsid.cli imports every command module to build its parser, so a command module imports only the
standard library and light flexsid modules at module level; the numerical packages (numpy, scipy,
scikit-fem, h5py, about 1 s to import) are imported inside ``run``, so that ``flexsid --help`` and a
usage error answer in a tenth of a second. This is the one deliberate exception to module-level
imports in flexsid (besides optional dependencies such as matplotlib and dask).
"""
