"""The user cache folder of flexsid (SID files made from shipped models, for the paper's examples and
shipped systems): ``$FLEXSID_CACHE_DIR`` if set, else the platform's user cache folder (platformdirs:
``~/.cache/flexsid`` on Linux, ``~/Library/Caches/flexsid`` on macOS, ``%LOCALAPPDATA%\\flexsid\\Cache``
on Windows), else a per-user folder in the temporary folder. Never the installed package or the source
tree. The folder in use is printed once per run (not with ``-q``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .console import note
from .errors import InputError

ENV_CACHE = "FLEXSID_CACHE_DIR"
_announced: set = set()


def _candidates() -> list[Path]:
    out = []
    if os.environ.get(ENV_CACHE):
        return [Path(os.environ[ENV_CACHE]).expanduser()]
    try:
        from platformdirs import user_cache_dir

        out.append(Path(user_cache_dir("flexsid", appauthor=False)))
    except ImportError:  # platformdirs is a core dependency; a bare source tree still works
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        out.append(Path(base) / "flexsid")
    user = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    out.append(Path(tempfile.gettempdir()) / f"flexsid-cache-{user}")
    return out


def cache_dir(sub: str | None = None, announce: bool = True) -> Path:
    """A writable cache folder (``sub`` inside it), made if missing.

    Raises InputError naming ``FLEXSID_CACHE_DIR`` when no candidate is writable."""
    tried = []
    for base in _candidates():
        d = base / sub if sub else base
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            tried.append(f"{d} ({exc.strerror or exc})")
            continue
        if os.access(d, os.W_OK):
            if announce and base not in _announced:
                _announced.add(base)
                note(f"flexsid: cache folder {base}")
            return d
        tried.append(f"{d} (not writable)")
    raise InputError(f"no writable cache folder (tried {'; '.join(tried)}); set {ENV_CACHE} to a writable folder")
