"""SID files of the paper's examples, made once per (model text, mode-set text, overrides,
flexsid version) and kept in a user cache folder, never in the installed data folder."""

from __future__ import annotations

import hashlib
from pathlib import Path


def cached_sid(model_file: Path, modeset_file: Path, overrides: dict, folder: Path, stem: str) -> Path:
    """The SID of ``model_file`` (with ``overrides``) reduced with ``modeset_file``, in ``folder``."""
    from flexsid import __version__
    from preprocess.model_file import load_model
    from reducer.reduce import reduce_to_file

    h = hashlib.sha256()
    for part in (__version__, Path(model_file).read_text(), Path(modeset_file).read_text(),
                 repr(sorted(overrides.items(), key=str))):
        h.update(part.encode())
    out = Path(folder) / f"{stem}_{h.hexdigest()[:16]}.sid.h5"
    if not _usable(out):  # written atomically: a crash never leaves a half file in the cache
        reduce_to_file(load_model(model_file, overrides), modeset_file, out)
    return out


def _usable(path: Path) -> bool:
    """True for a cached SID that reads back (checksum and schema): a damaged, edited or older
    file (one written before SID files carried their checksum) is made again."""
    from flexsid.errors import InputError
    from flexsid.sid import read_sid_hdf5

    if not path.is_file():
        return False
    try:
        read_sid_hdf5(path)
    except InputError:
        return False
    return True
