"""Outputs under attack: device nodes, FIFOs, links, full and read-only disks, SIGTERM, NaN, CSV quoting."""

import csv
import io
import json
import os
import signal
import socket
import stat
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from flexsid import atomic
from flexsid.atomic import atomic_path, sweep_stale, write_bytes, write_csv, write_json, write_text
from flexsid.cli import main
from flexsid.errors import InputError

MODES = ["modes", "paper_beam", "--bc", "cantilever", "--count", "2"]
root_only = pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="needs root (POSIX)")


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "flexsid.cli", *args], capture_output=True, text=True, **kw)


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".part" in p.name)


# --- what is not a regular file is never replaced ---------------------------------------------

@root_only
def test_a_null_device_stays_a_device(tmp_path):
    dev = tmp_path / "null"
    os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    r = cli(*MODES, "--json", str(dev))
    assert r.returncode == 0, r.stderr
    assert stat.S_ISCHR(os.lstat(dev).st_mode) and os.lstat(dev).st_rdev == os.makedev(1, 3)
    with atomic_path(dev, ".png") as tmp:  # the file-name writers (PNG, VTU, HDF5) too
        tmp.write_bytes(b"x" * 1000)
    assert stat.S_ISCHR(os.lstat(dev).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"]


@root_only
def test_a_device_that_is_full(tmp_path, capsys):
    dev = tmp_path / "full"
    os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 7))  # like /dev/full: every write fails with ENOSPC
    assert main([*MODES, "--json", str(dev)]) == 1
    assert one_line(capsys.readouterr().err) == "flexsid modes: error: full: cannot write: No space left on device"
    assert stat.S_ISCHR(os.lstat(dev).st_mode)


@root_only
def test_a_block_device_is_refused(tmp_path):
    dev = tmp_path / "disk"
    os.mknod(dev, 0o600 | stat.S_IFBLK, os.makedev(240, 0))
    with pytest.raises(InputError, match="disk: cannot write: it is a block device"):
        write_json(dev, {"a": 1})
    assert stat.S_ISBLK(os.lstat(dev).st_mode)


def test_a_fifo_is_written_through(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()), daemon=True)
    reader.start()
    write_json(fifo, {"f": [1.0, 2.0]})
    reader.join(10)
    assert json.loads(got[0]) == {"f": [1.0, 2.0]}
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def test_a_socket_is_refused(tmp_path):
    sock_path = tmp_path / "s"
    s = socket.socket(socket.AF_UNIX)
    try:
        s.bind(str(sock_path))
        with pytest.raises(InputError, match="s: cannot write: it is a socket"):
            write_text(sock_path, "x")
        assert stat.S_ISSOCK(os.lstat(sock_path).st_mode)
    finally:
        s.close()


def test_stdout_links_are_written_through(tmp_path, capfd):
    r = cli(*MODES, "--json", "/dev/stdout")
    assert r.returncode == 0, r.stderr
    assert len(json.loads(r.stdout[r.stdout.index("{"):])["frequencies_hz"]) == 2
    link = tmp_path / "out.json"
    link.symlink_to("/dev/stdout")
    assert main([*MODES, "--json", str(link)]) == 0
    out = capfd.readouterr().out
    assert len(json.loads(out[out.index("{"):])["frequencies_hz"]) == 2
    assert link.is_symlink() and os.readlink(link) == "/dev/stdout"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


PIPE_WRITER = textwrap.dedent("""
    import sys
    from flexsid import cli
    from flexsid.atomic import atomic_path, write_text

    def add_arguments(p):
        p.add_argument("how")

    def run(args):
        if args.how == "text":
            write_text("/dev/stdout", "x" * 2_000_000)
        else:
            with atomic_path("/dev/stdout", ".png") as tmp:
                tmp.write_bytes(b"x" * 2_000_000)
        return 0

    cli.COMMANDS["pipe"] = ("__main__", "write much to standard output")
    sys.exit(cli.main(["pipe", sys.argv[1]]))
""")


@pytest.mark.parametrize("how", ["text", "path"])
def test_a_reader_that_leaves_is_quiet(how):
    p = subprocess.Popen([sys.executable, "-c", PIPE_WRITER, how], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert p.stdout.read(3) == b"xxx"
    p.stdout.close()  # like | head -c 3
    err = p.stderr.read()
    assert p.wait(20) == 0 and err == b""


def test_stdout_redirected_to_a_file_keeps_its_offset(tmp_path):
    out = tmp_path / "log.txt"
    code = "from flexsid.atomic import write_text; print('before', flush=True); write_text('/dev/fd/1', 'json\\n')"
    with open(out, "w") as fh:
        subprocess.run([sys.executable, "-c", code], stdout=fh, check=True)
    assert out.read_text() == "before\njson\n"


# --- links, permissions, temporary files --------------------------------------------------------

def test_a_symlink_stays_a_link_and_its_target_is_written(tmp_path):
    real = tmp_path / "data" / "m.json"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "m.json"
    link.symlink_to(real)
    assert main([*MODES, "--json", str(link)]) == 0
    assert link.is_symlink() and link.resolve() == real
    assert len(json.loads(real.read_text())["frequencies_hz"]) == 2
    assert leftovers(tmp_path) == [] and leftovers(real.parent) == []


def test_permission_bits_are_kept(tmp_path):
    old = tmp_path / "old.json"
    old.write_text("x")
    os.chmod(old, 0o640)
    write_json(old, {"a": 1})
    assert stat.S_IMODE(os.stat(old).st_mode) == 0o640
    mask = os.umask(0o027)
    try:
        write_json(tmp_path / "new.json", {"a": 1})
    finally:
        os.umask(mask)
    assert stat.S_IMODE(os.stat(tmp_path / "new.json").st_mode) == 0o640


def test_stale_temp_files_are_swept(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        host = atomic._HOST
        stale = tmp_path / f".m.json.{dead.pid}-{host}.abcd1234.part.json"
        running = tmp_path / f".m.json.{live.pid}-{host}.abcd1234.part.json"
        other_host = tmp_path / f".m.json.{dead.pid}-ffffff.abcd1234.part.json"
        old = tmp_path / f".m.json.{live.pid}-ffffff.abcd1235.part.json"
        for p in (stale, running, other_host, old):
            p.write_text("half")
        os.utime(old, (time.time() - 2 * 86400,) * 2)
        mine = tmp_path / "notes.part.txt"
        mine.write_text("a user's file")
        write_text(tmp_path / "m.json", "new")  # every write sweeps its folder
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
            ["m.json", running.name, other_host.name, mine.name])
        assert sweep_stale(tmp_path) == []
    finally:
        live.kill()
        live.wait()
    assert sweep_stale(tmp_path) == [running]


def test_temp_names_carry_the_pid(tmp_path):
    with atomic_path(tmp_path / "a.vtu") as tmp:
        assert tmp.name.startswith(f".a.vtu.{os.getpid()}-") and tmp.name.endswith(".part.vtu")
        assert atomic._TMP_RE.match(tmp.name)
        tmp.write_text("x")


# --- SIGTERM: the old file intact, no .part ------------------------------------------------------

SLOW_WRITER = textwrap.dedent("""
    import sys, time
    from flexsid import cli
    from flexsid.atomic import atomic_path

    def add_arguments(p):
        p.add_argument("target")

    def run(args):
        with atomic_path(args.target) as tmp:
            tmp.write_text("half written")
            print("writing", flush=True)
            time.sleep(60)
        return 0

    cli.COMMANDS["slowwrite"] = ("__main__", "a write that takes a minute")
    sys.exit(cli.main(["slowwrite", sys.argv[1]]))
""")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_in_the_middle_of_a_write(tmp_path, sig):
    target = tmp_path / "out.json"
    target.write_text("old")
    # the signal's default disposition in the child: a test runner's worker may ignore SIGHUP (as nohup
    # does), and flexsid keeps an ignored SIGHUP ignored
    p = subprocess.Popen([sys.executable, "-c", SLOW_WRITER, str(target)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, preexec_fn=lambda: signal.signal(sig, signal.SIG_DFL))
    try:
        assert p.stdout.readline().strip() == "writing"
        assert len(leftovers(tmp_path)) == 1
        p.send_signal(sig)
        out, err = p.communicate(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 128 + sig
    assert f"terminated by {signal.Signals(sig).name}" in one_line(err)
    assert target.read_text() == "old"
    assert leftovers(tmp_path) == []


# --- full, read-only and wrong-kind targets ------------------------------------------------------

def test_full_disk_ends_in_one_line(small_tmpfs, fill_disk, tmp_path):
    full = small_tmpfs
    assert main([*MODES, "--json", str(full / "m.json")]) == 0
    before = (full / "m.json").read_bytes()
    fill_disk(full)
    r = cli(*MODES[:-1], "4", "--json", str(full / "m.json"), "--plot", str(full / "m.png"))
    assert r.returncode == 1
    assert one_line(r.stderr) == "flexsid modes: error: m.json: cannot write: No space left on device"
    assert (full / "m.json").read_bytes() == before
    assert sorted(p.name for p in full.iterdir()) == ["filler.bin", "m.json"]


def test_full_disk_png_vtu_and_bytes(small_tmpfs, fill_disk, capsys):
    full = small_tmpfs
    write_bytes(full / "b.sid.h5", b"old")
    fill_disk(full)
    assert main([*MODES, "--plot", str(full / "m.png")]) == 1
    assert "m.png: cannot write: No space left on device" in one_line(capsys.readouterr().err)
    assert main([*MODES, "--vtu", str(full / "m.vtu")]) == 1
    assert "m.vtu: cannot write: No space left on device" in one_line(capsys.readouterr().err)
    with pytest.raises(InputError, match=r"^b\.sid\.h5: cannot write: No space left on device$"):
        write_bytes(full / "b.sid.h5", b"\1" * 400_000)
    with pytest.raises(InputError, match=r"^m\.json: cannot write: No space left on device$"):
        write_text(full / "new" / "deeper" / "m.json", "x" * 400_000)
    assert (full / "b.sid.h5").read_bytes() == b"old"
    assert sorted(p.name for p in full.iterdir()) == ["b.sid.h5", "filler.bin"]


def test_read_only_file_system(small_tmpfs, capsys):
    write_text(small_tmpfs / "m.json", "old")
    r = subprocess.run(["mount", "-o", "remount,ro", str(small_tmpfs)], capture_output=True)
    if r.returncode != 0:
        pytest.skip("cannot remount read-only here")
    try:
        assert main([*MODES, "--json", str(small_tmpfs / "m.json")]) == 1
        assert one_line(capsys.readouterr().err).endswith("m.json: cannot write: Read-only file system")
        assert (small_tmpfs / "m.json").read_text() == "old"
    finally:
        subprocess.run(["mount", "-o", "remount,rw", str(small_tmpfs)], capture_output=True)
    assert sorted(p.name for p in small_tmpfs.iterdir()) == ["m.json"]


def test_a_folder_and_a_file_as_parent(tmp_path, capsys):
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / "keep.txt").write_text("k")
    assert main([*MODES, "--json", str(folder)]) == 1
    assert one_line(capsys.readouterr().err) == "flexsid modes: error: out: cannot write: it is a folder"
    parent = tmp_path / "plain.txt"
    parent.write_text("p")
    assert main([*MODES, "--json", str(parent / "sub" / "m.json")]) == 1
    err = one_line(capsys.readouterr().err)
    assert err.startswith("flexsid modes: error: m.json: cannot write: ") and "plain.txt is not a folder" in err
    assert parent.read_text() == "p" and sorted(p.name for p in folder.iterdir()) == ["keep.txt"]
    with pytest.raises(InputError, match="cannot write"):
        write_text(tmp_path / ("x" * 300), "name too long")
    loop = tmp_path / "loop.json"
    loop.symlink_to("loop.json")
    with pytest.raises(InputError, match="loop.json: cannot write: Too many levels of symbolic links"):
        write_text(loop, "x")
    with pytest.raises(InputError, match="cannot write: the name holds a NUL character"):
        write_text(tmp_path / "a\0b.json", "x")
    assert leftovers(tmp_path) == []


# --- JSON and CSV content ------------------------------------------------------------------------

def test_no_nan_or_inf_in_json(tmp_path):
    obj = {"a": float("nan"), "b": [1.0, float("inf"), -float("inf")], "c": np.array([np.nan, 2.0]),
           "d": np.float64(np.inf), "e": np.int64(3), "f": {"g": (np.float32(np.nan), True, None)}}
    write_json(tmp_path / "x.json", obj)
    text = (tmp_path / "x.json").read_text()

    def refuse(name):
        raise ValueError(name)

    back = json.loads(text, parse_constant=refuse)
    assert back == {"a": None, "b": [1.0, None, None], "c": [None, 2.0], "d": None, "e": 3,
                    "f": {"g": [None, True, None]}}


def test_csv_quotes_names(tmp_path):
    header = ["t", "body a,b", 'say "hi"', "two\nlines"]
    rows = [[0.0, 1.5, np.float64(2.0), np.int64(3)], [0.1, float("nan"), 1e-300, "x,y"]]
    write_csv(tmp_path / "x.csv", header, rows)
    with open(tmp_path / "x.csv", newline="") as fh:
        back = list(csv.reader(fh))
    assert back[0] == header
    assert back[1] == ["0.0", "1.5", "2.0", "3"] and back[2] == ["0.1", "nan", "1e-300", "x,y"]


def test_compare_csv_with_a_comma_in_a_set_name():
    from reducer.compare_plots import csv_text

    x = np.array([0.0, 1.0])
    static = {"Fn": x + 1, "Lb": x + 2, "fe_Fn": x + 3, "fe_Lb": x + 4}
    comp = SimpleNamespace(x=x, sets=[SimpleNamespace(name="C7,tip", static=static)])
    rows = list(csv.reader(io.StringIO(csv_text(comp))))
    assert rows[0] == ["x_m", "fe_Fn_N", "fe_Lb_Nm", "C7,tip_Fn_N", "C7,tip_Lb_Nm"]
    assert rows[2] == ["1", "4", "5", "2", "3"]


# --- errors that escape a command: one line ------------------------------------------------------

RAISER = textwrap.dedent("""
    import sys
    from flexsid import cli

    def add_arguments(p):
        p.add_argument("what")

    def run(args):
        if args.what == "memory":
            raise MemoryError()
        if args.what == "recursion":
            def f(n):
                return f(n + 1)
            f(0)
        if args.what == "overflow":
            import math
            math.exp(1000)
        if args.what == "oserror":
            open("/nonexistent/folder/file.txt")
        if args.what == "pipe":
            raise BrokenPipeError()
        return 0

    cli.COMMANDS["raiser"] = ("__main__", "raise an error")
    sys.exit(cli.main(sys.argv[1:]))
""")


@pytest.mark.parametrize("what,expect", [
    ("memory", "out of memory; "), ("recursion", "nested too deeply"), ("overflow", "number out of range"),
    ("oserror", "/nonexistent/folder/file.txt: No such file or directory"), ("pipe", None)])
def test_escaping_errors_are_one_line(what, expect):
    r = subprocess.run([sys.executable, "-c", RAISER, "raiser", what], capture_output=True, text=True)
    if expect is None:
        assert r.returncode == 0 and r.stderr == ""
        return
    assert r.returncode == 1
    line = one_line(r.stderr)
    assert line.startswith("flexsid raiser: error: ") and expect in line
    if what != "memory":
        return
    assert "FLEXSID_MAX_MEMORY" in line
    r = subprocess.run([sys.executable, "-c", RAISER, "--traceback", "raiser", what], capture_output=True, text=True)
    assert "Traceback" in r.stderr
