"""Where flexsid's shipped data lives (models, mode sets, systems)."""

from __future__ import annotations

from pathlib import Path


def data_dir() -> Path:
    """The folder of shipped data (``data/`` of the source tree, installed as ``flexsid_data``)."""
    try:
        import flexsid_data

        return Path(flexsid_data.__file__).resolve().parent
    except ImportError:  # running from a source tree without install
        return Path(__file__).resolve().parent.parent / "data"


def resolve_data_file(name_or_path: str, subdir: str, suffix: str = ".toml") -> Path:
    """A path as given if it exists, else ``data/<subdir>/<name><suffix>``."""
    p = Path(name_or_path)
    if p.exists():
        return p
    cand = data_dir() / subdir / (name_or_path if name_or_path.endswith(suffix) else name_or_path + suffix)
    if cand.exists():
        return cand
    return p
