"""SID files made from shipped (or the user's) models and mode sets, made once per (model text, mode-set
text, overrides, flexsid version, the code that makes a SID) and kept in the user cache folder
(:func:`flexsid.cache.cache_dir`), never in the installed data folder or the source tree."""

from __future__ import annotations

import hashlib
from pathlib import Path

from flexsid import __version__
from flexsid.errors import InputError
from flexsid.sid import read_sid_hdf5
from preprocess.model_file import load_model
from reducer.reduce import reduce_to_file


_CODE_DIGEST: list[str] = []
SID_CODE = ("preprocess", "reducer")  # the packages whose code makes a SID (with flexsid's SID modules)


def code_digest() -> str:
    """SHA-256 over the source of the code that makes a SID (preprocess/, reducer/, flexsid/sid*.py),
    once per process: a cached SID made by other code (a development tree between versions) is made
    again instead of being taken for the SID this code would make."""
    if not _CODE_DIGEST:
        root = Path(__file__).resolve().parents[2]
        files = sorted(f for pkg in SID_CODE for f in (root / pkg).glob("*.py"))
        files += sorted((root / "flexsid").glob("sid*.py"))
        h = hashlib.sha256()
        for f in files:
            h.update(f.name.encode())
            h.update(f.read_bytes())
        _CODE_DIGEST.append(h.hexdigest())
    return _CODE_DIGEST[0]


def cached_path(model_file: Path, modeset_file: Path, overrides: dict, folder: Path, stem: str) -> Path:
    """Where :func:`cached_sid` keeps the SID of these inputs (the name carries a hash of their content).

    Parameters
    ----------
    model_file, modeset_file : Path
        The model and mode-set files (TOML); their text enters the hash.
    overrides : dict
        Dotted model-file fields and their values (they enter the hash).
    folder : Path
        The cache folder.
    stem : str
        The file name's first part (``<stem>_<16 hex digits>.sid.h5``).
    """
    h = hashlib.sha256()
    for part in (__version__, code_digest(), Path(model_file).read_text(), Path(modeset_file).read_text(),
                 repr(sorted(overrides.items(), key=str))):
        h.update(part.encode())
    return Path(folder) / f"{stem}_{h.hexdigest()[:16]}.sid.h5"


def cached_sid(model_file: Path, modeset_file: Path, overrides: dict, folder: Path, stem: str,
               on_make=None) -> Path:
    """The SID of ``model_file`` (with ``overrides``) reduced with ``modeset_file``, in ``folder``.

    Parameters
    ----------
    model_file, modeset_file, overrides, folder, stem
        As :func:`cached_path`.
    on_make : callable, optional
        ``on_make(path)`` is called before a reduction (not when the cached file is usable).
    """
    out = cached_path(model_file, modeset_file, overrides, folder, stem)
    if not _usable(out):  # written atomically: a crash never leaves a half file in the cache
        if on_make is not None:
            on_make(out)
        reduce_to_file(load_model(model_file, overrides or None), modeset_file, out)
    return out


def _usable(path: Path) -> bool:
    """True for a cached SID that reads back (checksum and schema): a damaged, edited or older
    file (one written before SID files carried their checksum) is made again."""
    if not path.is_file():
        return False
    try:
        read_sid_hdf5(path)
    except InputError:
        return False
    return True
