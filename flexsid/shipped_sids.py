"""SID files that a system file asks for by model and mode set, made into the user cache.

A flexible body of a system file may name its SID by what it is made of instead of by file::

    sid = { model = "paper_beam", modeset = "T2" }
    sid = { model = "my_beam.toml", modeset = "C7", overrides = { "material.youngs_modulus" = 7.0e10 } }

``model`` and ``modeset`` are files (relative to the system file) or the names of shipped ones
(data/models, data/modesets); ``overrides`` are dotted fields of the model file. :class:`SidResolver`
reduces the model with the mode set once and keeps the SID in ``flexsid.cache.cache_dir("systems")``,
keyed by the content of both files, the overrides and the flexsid version (a changed input makes a new
SID; an unchanged one is read back). mbs itself never reduces: the command line passes a resolver to
:func:`mbs.system_file.load_system_file`.
"""

from __future__ import annotations

import logging
from pathlib import Path

from flexsid.cache import cache_dir
from flexsid.console import note
from flexsid.errors import InputError
from flexsid.paper.sid_cache import cached_sid
from flexsid.paths import data_dir, resolve_near, shipped_file

log = logging.getLogger(__name__)

CACHE_SUB = "systems"


def _find(name: str, base: Path, subdir: str, what: str, file: str, field: str) -> Path:
    """A model or mode-set file: relative to ``base`` (the system file's folder) or absolute, else shipped."""
    found = resolve_near(name, base, subdir)
    if found is not None and not found.is_file():  # a folder of that name beside the system file
        found = shipped_file(name, subdir)
    if found is not None:
        return found
    p = Path(name).expanduser()
    local = p if p.is_absolute() else base / p
    names = sorted(f.stem for f in (data_dir() / subdir).glob("*.toml"))
    raise InputError(f"names {what} {name!r}, found neither the file {local} nor a shipped {what} "
                     f"(shipped: {', '.join(names)})", file=file, field=field)


class SidResolver:
    """``resolver(spec, base=..., file=..., field=...) -> Path``: the SID of ``spec`` (keys ``model``,
    ``modeset``, ``overrides``) in the user cache, made on first use; each spec is resolved once per
    resolver (a system with ten bodies of one SID reduces once)."""

    def __init__(self, folder: Path | None = None):
        self._folder = folder
        self._done: dict = {}

    @property
    def folder(self) -> Path:
        if self._folder is None:
            self._folder = cache_dir(CACHE_SUB)
        return self._folder

    def __call__(self, spec: dict, *, base: Path, file: str | None = None, field: str = "sid") -> Path:
        model = _find(spec["model"], Path(base), "models", "model", file, f"{field}.model")
        modeset = _find(spec["modeset"], Path(base), "modesets", "mode set", file, f"{field}.modeset")
        overrides = dict(spec.get("overrides") or {})
        key = (str(model.resolve()), str(modeset.resolve()), repr(sorted(overrides.items(), key=str)))
        if key not in self._done:
            def making(path, m=model, s=modeset):
                note(f"flexsid: reducing {m.stem} with mode set {s.stem} into the cache ({path.name})")

            self._done[key] = cached_sid(model, modeset, overrides, self.folder, f"{model.stem}_{modeset.stem}",
                                         on_make=making)
            log.info("SID of %s with mode set %s: %s", model.stem, modeset.stem, self._done[key])
        return self._done[key]
