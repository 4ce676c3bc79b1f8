"""Where flexsid's shipped data lives (models, mode sets, systems, pipelines) and how a name finds it."""

from __future__ import annotations

from pathlib import Path


def data_dir() -> Path:
    """The folder of shipped data (``data/`` of the source tree, installed as ``flexsid_data``)."""
    try:
        import flexsid_data

        return Path(flexsid_data.__file__).resolve().parent
    except ImportError:  # running from a source tree without install
        return Path(__file__).resolve().parent.parent / "data"


def shipped_file(name: str, subdir: str, suffix: str = ".toml") -> Path | None:
    """``data/<subdir>/<name><suffix>`` of the shipped data when it exists, else None. ``name`` is a bare
    name (``paper_beam``), a file name (``paper_beam.toml``) or a path written as in the source tree
    (``data/models/paper_beam.toml``), so that the lines of the README work from any folder."""
    p = Path(name)
    parts = p.parts
    if len(parts) >= 3 and parts[-3:-1] == ("data", subdir):
        p = Path(parts[-1])
    elif len(parts) != 1:
        return None
    stem = p.name if p.name.endswith(suffix) else p.name + suffix
    cand = data_dir() / subdir / stem
    return cand if cand.is_file() else None


def resolve_near(name: str, base: Path, subdir: str, suffix: str = ".toml") -> Path | None:
    """A file named in another file: ``name`` relative to ``base`` (that file's folder) or absolute when
    it exists, else the shipped one of that name (:func:`shipped_file`), else None."""
    p = Path(name).expanduser()
    local = p if p.is_absolute() else Path(base) / p
    if local.exists():
        return local
    return shipped_file(name, subdir, suffix)


def resolve_data_file(name_or_path: str, subdir: str, suffix: str = ".toml") -> Path:
    """A path as given if it exists, else the shipped ``data/<subdir>/<name><suffix>`` (see
    :func:`shipped_file`), else the path as given (the reader then says it is missing)."""
    p = Path(name_or_path)
    if p.exists():
        return p
    return shipped_file(str(name_or_path), subdir, suffix) or p


def is_shipped(path) -> bool:
    """True for a file inside the shipped data folder (never written into: outputs go elsewhere)."""
    try:
        Path(path).resolve().relative_to(data_dir())
    except (ValueError, OSError):
        return False
    return True
