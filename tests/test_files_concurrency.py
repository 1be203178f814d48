"""Two processes writing the same results folder at the same instant, 100 times over.

Each round both writers pass a barrier and run ``atomic_output(OUT, force=True)`` over the
existing result. Whatever the interleaving: no folder is destroyed (OUT always holds one
complete result), no traceback, at least one writer wins and a loser is refused cleanly
("another run, pid N, is writing OUT"), and no ``.partial-*``, ``.old-*`` or lock is left.
"""

import multiprocessing as mp
import traceback
from pathlib import Path

from acoustics_casadi.core.errors import OutputBusyError
from acoustics_casadi.persistence.files import MARKER, atomic_output

ROUNDS = 100


def _writer(ident, out, barrier, rounds, queue):
    for k in range(rounds):
        barrier.wait()
        try:
            with atomic_output(out, force=True) as tmp:
                for j in range(3):                     # a result of several files
                    (tmp / f"part{j}.txt").write_text(f"{k} {ident}")
            queue.put((k, ident, "won", ""))
        except OutputBusyError as exc:
            queue.put((k, ident, "refused", str(exc)))
        except BaseException:  # noqa: BLE001 - reported to the test, which fails on it
            queue.put((k, ident, "crashed", traceback.format_exc()))
        barrier.wait()                                 # the test looks at OUT between rounds


def _complete(out: Path):
    """OUT holds one whole result of one writer (all parts from the same round and writer)."""
    texts = {(out / f"part{j}.txt").read_text() for j in range(3)}
    return len(texts) == 1 and (out / MARKER).is_file()


def test_two_concurrent_writers_never_destroy_a_folder(tmp_path):
    out = tmp_path / "res"
    with atomic_output(out) as tmp:
        for j in range(3):
            (tmp / f"part{j}.txt").write_text("start")
    ctx = mp.get_context("spawn")
    barrier, queue = ctx.Barrier(3), ctx.Queue()
    procs = [ctx.Process(target=_writer, args=(i, out, barrier, ROUNDS, queue)) for i in (0, 1)]
    for p in procs:
        p.start()
    outcomes, broken = [], []
    try:
        for _ in range(ROUNDS):
            barrier.wait(timeout=60)                   # go
            barrier.wait(timeout=60)                   # both done
            if not _complete(out):
                broken.append(sorted(q.name for q in out.iterdir()))
            leftovers = [q.name for q in (*tmp_path.iterdir(), *out.iterdir())
                         if ".partial-" in q.name or ".old-" in q.name or ".lock" in q.name]
            assert leftovers == [], leftovers
        outcomes = [queue.get(timeout=60) for _ in range(2 * ROUNDS)]
    finally:
        for p in procs:
            p.join(timeout=60)
            if p.is_alive():
                p.kill()
    assert broken == []
    crashed = [o for o in outcomes if o[2] == "crashed"]
    assert crashed == [], crashed[0][3]
    print("outcomes:", {s: sum(o[2] == s for o in outcomes) for s in ("won", "refused")})
    for k in range(ROUNDS):
        mine = [o for o in outcomes if o[0] == k]
        assert any(o[2] == "won" for o in mine)
        for o in mine:
            if o[2] == "refused":
                assert "another run" in o[3] and str(out) in o[3] and "\n" not in o[3]
