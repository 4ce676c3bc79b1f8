"""flexsid: FE models to flexible-body Standard Input Data (SID) and multibody simulation.

The package ``flexsid`` holds what all parts share (errors, atomic file writing, data paths)
and the command line. The physics lives in ``preprocess`` (FE), ``reducer`` (mode sets, SID)
and ``mbs`` (the multibody solver).
"""

__version__ = "0.1.0"
