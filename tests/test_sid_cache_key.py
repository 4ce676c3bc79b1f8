"""The cached SIDs of shipped systems and the paper's examples are keyed by the code that makes a SID,
not only by flexsid's version: a SID made by other code is made again."""

from flexsid.paper import sid_cache
from flexsid.paths import data_dir


def test_cache_key_follows_the_sid_code(tmp_path, monkeypatch):
    model, modeset = data_dir() / "models" / "paper_beam.toml", data_dir() / "modesets" / "C1.toml"
    a = sid_cache.cached_path(model, modeset, {}, tmp_path, "b")
    assert a == sid_cache.cached_path(model, modeset, {}, tmp_path, "b")  # stable within a process
    assert len(sid_cache.code_digest()) == 64
    monkeypatch.setattr(sid_cache, "_CODE_DIGEST", ["0" * 64])  # other code
    assert sid_cache.cached_path(model, modeset, {}, tmp_path, "b") != a
