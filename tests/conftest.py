import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import shutil  # noqa: E402
import tempfile  # noqa: E402

import pytest  # noqa: E402

# the SID cache (flexsid.cache) of the whole run, commands run as subprocesses included, lies in a
# temporary folder removed at the end: tests never write into the user's cache folder
_CACHE = tempfile.mkdtemp(prefix="flexsid-test-cache-")
os.environ["FLEXSID_CACHE_DIR"] = _CACHE
os.environ.setdefault("FLEXSID_PROGRESS", "0")


# hypothesis: 30 examples per property in the default run; FLEXSID_FUZZ=thorough for 300 (an hour's
# fuzzing is `FLEXSID_FUZZ=thorough pytest tests/test_fuzz_*.py`)
from hypothesis import settings as _hypothesis_settings  # noqa: E402  (the test extra)

_hypothesis_settings.register_profile("default", max_examples=30, deadline=None)
_hypothesis_settings.register_profile("thorough", max_examples=300, deadline=None)
_hypothesis_settings.load_profile(os.environ.get("FLEXSID_FUZZ", "default"))


def pytest_unconfigure(config):
    shutil.rmtree(_CACHE, ignore_errors=True)


@pytest.fixture(scope="session")
def paper_beam():
    from preprocess.model_file import load_model

    return load_model("paper_beam")



@pytest.fixture
def small_tmpfs(tmp_path):
    """A 200 KB tmpfs mounted at tmp_path/full (root only; skipped elsewhere): a disk that fills up."""
    import subprocess

    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mnt = tmp_path / "full"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode(errors='replace').strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.fixture
def fill_disk():
    """A function ``fill(folder, keep_bytes=0)`` that fills ``folder``'s file system (returns the filler)."""
    return _fill_disk


def _fill_disk(folder, keep_bytes: int = 0):
    filler = os.path.join(folder, "filler.bin")
    st = os.statvfs(folder)
    free = st.f_bavail * st.f_frsize
    with open(filler, "wb") as fh:
        try:
            fh.write(b"\0" * max(free - keep_bytes, 0))
            fh.flush()
        except OSError:
            pass
    return filler
