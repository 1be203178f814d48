"""Environment faults while writing a results folder: one clear error, nothing lost.

Full disk (a patched writer and a small tmpfs), read-only target (a read-only tmpfs: root ignores
chmod), permission denied, a mount point as the target, --force next to a user's file, the lock
of a folder, stale partial folders of killed writers, SIGTERM and SIGKILL in the middle of a
write, and the forked child that must not clean up its parent's folder.
"""

import errno
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from acoustics_casadi.core import folderlock
from acoustics_casadi.core.errors import AcousticsError, OutputBusyError, OutputWriteError
from acoustics_casadi.persistence.files import (MARKER, OutputExistsError, OutputExistsError,
                                                atomic_output, check_output, manifest)

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))


def _leftovers(*folders):
    """Partial, moved-aside and lock entries in ``folders`` (there must be none)."""
    return [p.name for f in folders if f.is_dir() for p in f.iterdir()
            if any(k in p.name for k in (".partial-", ".old-", ".lock"))]


def _result(out, files=("a.txt",), text="old"):
    with atomic_output(out, force=True) as tmp:
        for name in files:
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_text(text)


@pytest.fixture
def tmpfs(tmp_path):
    """``mount(path, size, ro=False)``: a tmpfs at ``path`` (skips where mounting is refused)."""
    mounted = []

    def mount(path, size="1m", ro=False):
        path.mkdir(parents=True, exist_ok=True)
        opts = f"size={size}" + (",ro" if ro else "")
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
        mounted.append(path)
        return path

    yield mount
    for p in reversed(mounted):
        subprocess.run(["umount", "-l", str(p)], capture_output=True)


def _remount_ro(path):
    r = subprocess.run(["mount", "-o", "remount,ro", str(path)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot remount read-only: {r.stderr.strip()}")


# ----------------------------------------------------------------------------- OSError -> one line
def test_full_disk_from_a_writer_is_one_error_and_the_old_folder_stays(tmp_path):
    out = tmp_path / "res"
    _result(out)
    with pytest.raises(OutputWriteError) as err:
        with atomic_output(out, force=True) as tmp:
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp / "spectra.csv"))
    msg = str(err.value)
    assert "spectra.csv" in msg and "full" in msg and "\n" not in msg
    assert err.value.errno == errno.ENOSPC and isinstance(err.value, (OSError, AcousticsError))
    assert (out / "a.txt").read_text() == "old" and _leftovers(tmp_path, out) == []


def test_permission_denied_names_the_fix(tmp_path):
    with pytest.raises(OutputWriteError, match="no permission") as err:
        with atomic_output(tmp_path / "res") as tmp:
            raise PermissionError(errno.EACCES, "Permission denied", str(tmp / "x.png"))
    assert "x.png" in str(err.value) and not (tmp_path / "res").exists()
    assert _leftovers(tmp_path) == []


def test_a_reading_error_is_not_called_a_write_error(tmp_path):
    """A missing input file inside the block stays what it is (it is not the folder's fault)."""
    with pytest.raises(FileNotFoundError):
        with atomic_output(tmp_path / "res"):
            open(tmp_path / "nowhere" / "mesh.msh")
    assert list(tmp_path.iterdir()) == []


def test_full_tmpfs(tmpfs, tmp_path):
    disk = tmpfs(tmp_path / "disk", size="64k")
    with pytest.raises(OutputWriteError, match="disk is full") as err:
        with atomic_output(disk / "res") as tmp:
            (tmp / "big.bin").write_bytes(b"x" * 1_000_000)
    assert str(disk / "res") in str(err.value)
    assert list(disk.iterdir()) == []                 # no partial folder, no lock file


def test_read_only_target_is_refused_before_any_work(tmpfs, tmp_path):
    disk = tmpfs(tmp_path / "ro")
    _result(disk / "res")
    _remount_ro(disk)
    for out, force in ((disk / "res", True), (disk / "new", False)):
        with pytest.raises(OutputWriteError, match="read-only"):
            check_output(out, force=force)
    worked = []
    with pytest.raises(OutputWriteError, match="read-only"):
        with atomic_output(disk / "res", force=True):
            worked.append(1)
    assert worked == [] and (disk / "res" / "a.txt").read_text() == "old"


def test_cli_read_only_out_is_rc2_one_line(tmpfs, tmp_path, capsys):
    from acoustics_casadi.cli.main import main

    disk = tmpfs(tmp_path / "ro", ro=True)
    t = time.perf_counter()
    assert main(["run", str(ROOT / "models" / "paper2d.toml"), "--out", str(disk / "o"),
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "read-only" in err[0] and str(disk / "o") in err[0]
    assert time.perf_counter() - t < 30                # refused before the FEM and the designs


def test_mount_point_target_is_written_and_replaced(tmpfs, tmp_path):
    """The partial folder lives inside a mount-point target: no rename crosses file systems."""
    mnt = tmpfs(tmp_path / "mnt")
    assert os.stat(mnt).st_dev != os.stat(tmp_path).st_dev
    with atomic_output(mnt) as tmp:
        assert os.stat(tmp).st_dev == os.stat(mnt).st_dev
        (tmp / "a.txt").write_text("1")
    with atomic_output(mnt, force=True) as tmp:
        (tmp / "b.txt").write_text("2")
    assert sorted(p.name for p in mnt.iterdir()) == sorted([MARKER, "b.txt"])
    assert os.path.ismount(mnt) and _leftovers(tmp_path, mnt) == []


# ----------------------------------------------------------------------------- --force and manifest
def test_force_refuses_a_file_the_run_did_not_write(tmp_path):
    out = tmp_path / "res"
    _result(out, files=("a.txt", "systems/k.npz"))
    assert manifest(out) == {"a.txt", "systems/", "systems/k.npz"}
    (out / "my_notes.md").write_text("mine")
    before = sorted(p.name for p in out.rglob("*"))
    for force in (True, False):
        with pytest.raises(OutputExistsError, match="my_notes.md") as err:
            check_output(out, force=force)
        assert "move that out" in str(err.value)
    with pytest.raises(OutputExistsError, match="my_notes.md"):
        with atomic_output(out, force=True):
            raise AssertionError("must not get here")
    assert sorted(p.name for p in out.rglob("*")) == before
    (out / "my_notes.md").unlink()                    # the remedy the message names works
    _result(out, files=("c.txt",), text="new")
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "c.txt"])


def test_hints_name_a_remedy_that_works(tmp_path):
    out = tmp_path / "res"
    _result(out)
    with pytest.raises(OutputExistsError, match="--force") as err:
        check_output(out)                             # a clean results folder: --force helps
    assert "pass --force to replace it" in str(err.value)   # the remedy that works here
    check_output(out, force=True)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("x")
    with pytest.raises(OutputExistsError) as err:
        check_output(mine)                            # not ours: --force would be refused too
    assert "--force to" not in str(err.value) and "another --out" in str(err.value)


# ----------------------------------------------------------------------------- locks
def _spawn(code, *args):
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(code), *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


HOLDER = """
    import sys, time
    from acoustics_casadi.persistence.files import atomic_output
    with atomic_output(sys.argv[1], force=True) as tmp:
        (tmp / "half.txt").write_text("x")
        print("writing", flush=True)
        time.sleep(60)
"""


def test_second_writer_is_refused_at_once_and_nothing_is_destroyed(tmp_path, capsys):
    from acoustics_casadi.cli.main import main

    out = tmp_path / "res"
    _result(out)
    proc = _spawn(HOLDER, out)
    try:
        assert proc.stdout.readline().strip() == "writing"
        with pytest.raises(OutputBusyError, match=f"another run, pid {proc.pid}, is writing"):
            check_output(out, force=True)
        t = time.perf_counter()
        assert main(["run", str(ROOT / "models" / "paper2d.toml"), "--out", str(out),
                     "--force", "--quiet"]) == 2
        assert time.perf_counter() - t < 20
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"pid {proc.pid}" in err[0]
    finally:
        proc.kill()
        proc.wait()
    assert (out / "a.txt").read_text() == "old"
    check_output(out, force=True)                     # the dead writer's lock is gone
    _result(out, files=("b.txt",))                    # and its partial folder is removed
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "b.txt"])
    assert _leftovers(tmp_path, out) == []


def test_another_thread_is_refused(tmp_path):
    import threading

    out = tmp_path / "res"
    seen = []
    with atomic_output(out):
        t = threading.Thread(target=lambda: seen.append(_try(out)))
        t.start()
        t.join()
    assert seen and isinstance(seen[0], OutputBusyError)
    assert not folderlock.held(out) and _leftovers(tmp_path) == []


def _try(out):
    try:
        check_output(out)
    except AcousticsError as exc:
        return exc
    return None


# ----------------------------------------------------------------------------- signals mid-write
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
@pytest.mark.parametrize("existing", [False, True])
def test_killed_mid_write_leaves_no_partial_after_the_next_run(tmp_path, sig, existing):
    code = """
        import sys, time
        from acoustics_casadi.core.signals import Terminated, handle_sigterm
        from acoustics_casadi.persistence.files import atomic_output
        handle_sigterm()
        try:
            with atomic_output(sys.argv[1], force=True) as tmp:
                (tmp / "half.txt").write_text("x")
                print("writing", flush=True)
                for _ in range(600):     # short sleeps: a signal that lands before a sleep
                    time.sleep(0.1)      # begins is handled at the next loop, not after 60 s
        except Terminated:
            print("terminated", file=sys.stderr)
            sys.exit(143)
    """
    out = tmp_path / "res"
    if existing:
        _result(out)
    proc = _spawn(code, out)
    assert proc.stdout.readline().strip() == "writing"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    if sig == signal.SIGTERM:
        assert proc.returncode == 143 and err.strip() == "terminated"
        assert _leftovers(tmp_path, out) == []         # cleaned up at once
    else:
        assert proc.returncode == -signal.SIGKILL
    assert (out / "a.txt").read_text() == "old" if existing else not out.exists()
    _result(out, files=("b.txt",), text="next")     # the next run removes the dead one's partial
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "b.txt"])
    assert _leftovers(tmp_path, out) == []


def test_forked_child_never_runs_the_parents_clean_up(tmp_path):
    """A child of fork_split that raises SystemExit or is interrupted leaves the parent's
    partial folder, lock and atexit handlers alone; the parent finishes its folder."""
    code = """
        import atexit, os, sys
        from pathlib import Path
        from acoustics_casadi.core.parallel import fork_split
        from acoustics_casadi.persistence.files import atomic_output
        out = Path(sys.argv[1])
        atexit.register(lambda: (out.parent / f"atexit-{os.getpid()}").write_text("ran"))
        parent = os.getpid()
        def child():
            if os.getpid() != parent:
                raise SystemExit(0)            # in the child only; the parent redoes it
            return 2
        with atomic_output(out) as tmp:
            first, second = fork_split(lambda: 1, child)
            (tmp / "done.txt").write_text(f"{first}{second}")
            print(os.getpid(), flush=True)
    """
    env = dict(ENV, ACOUSTICS_CASADI_PROCESSES="2")
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code), str(tmp_path / "res")],
                          capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 0, proc.stderr
    pid = int(proc.stdout.split()[-1])
    assert (tmp_path / "res" / "done.txt").read_text() == "12"
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"atexit-{pid}", "res"]


def test_cli_write_fault_outside_a_results_folder_is_one_line(tmpfs, tmp_path, capsys):
    """``modes --vtu`` onto a read-only disk: rc 2 and one line, not a traceback."""
    from acoustics_casadi.cli.main import main

    disk = tmpfs(tmp_path / "ro", ro=True)
    assert main(["modes", str(ROOT / "models" / "paper2d.toml"), "--n", "3", "--vtu",
                 str(disk / "modes.vtu")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("acoustics-casadi: error: cannot write") and "Traceback" not in err
    assert "read-only" in err[-1].lower() and "modes.vtu" in err[-1], err
