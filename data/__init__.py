"""flexsid's shipped data: models, mode sets, systems and load cases (TOML).

Installed as the package ``flexsid_data``; use :func:`flexsid.paths.data_dir` to locate it.
"""
