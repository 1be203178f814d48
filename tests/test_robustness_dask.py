"""Dask workers that die: one killed mid-study (the study completes, the loss is noted), all of
them gone (a clear, resumable error; the rerun completes from the cache), workers that ignore
Ctrl-C."""

import os
import signal
import threading
import time

import pytest

from acoustics_casadi.core.errors import AcousticsError

pytest.importorskip("distributed")

from acoustics_casadi.analysis.sweep_engine import SampleRunner, WorkersLostError  # noqa: E402


class SlowDouble:
    """A picklable evaluator that takes its time: ``{"y": 2 x}``."""

    def __init__(self, delay):
        self.delay = delay

    def fingerprint(self):
        return f"slow-double-{self.delay}"

    def __call__(self, sample):
        time.sleep(self.delay)
        return {"y": 2 * sample["x"]}


SAMPLES = [{"x": k} for k in range(10)]
EXPECTED = [{"y": 2 * k} for k in range(10)]


def _worker_pids(runner):
    client = runner._get_client()
    client.wait_for_workers(runner.n_workers, timeout=120)
    return sorted(client.run(os.getpid).values())


def _after_first_result(cache, action):
    """Run ``action()`` in a thread as soon as the first sample is cached."""
    def watch():
        deadline = time.monotonic() + 120
        while not list(cache.glob("*.json")) and time.monotonic() < deadline:
            time.sleep(0.02)
        action()
    t = threading.Thread(target=watch, daemon=True)
    t.start()
    return t


@pytest.mark.slow                       # a local cluster starts in 5-20 s on a loaded machine
def test_one_worker_killed_mid_study_completes_and_is_noted(tmp_path):
    cache = tmp_path / "cache"
    with SampleRunner(SlowDouble(0.3), n_workers=2, cache_dir=cache) as runner:
        pids = _worker_pids(runner)
        signals = [runner._get_client().run(lambda: signal.getsignal(signal.SIGINT))]
        t = _after_first_result(cache, lambda: os.kill(pids[0], signal.SIGKILL))
        results = runner(SAMPLES)
        t.join()
        lost = runner.workers_lost
    assert results == EXPECTED
    assert lost >= 1
    assert set(signals[0].values()) == {signal.SIG_IGN}   # Ctrl-C is the client's alone


@pytest.mark.slow
def test_all_workers_gone_is_a_resumable_error(tmp_path):
    cache = tmp_path / "cache"

    async def cannot_start(*a, **k):
        raise OSError("no memory for a new worker")

    runner = SampleRunner(SlowDouble(0.3), n_workers=2, cache_dir=cache, worker_timeout_s=2.0)
    try:
        pids = _worker_pids(runner)
        for nanny in runner._cluster.workers.values():
            nanny.instantiate = cannot_start            # no worker comes back
        t = _after_first_result(cache, lambda: [os.kill(p, signal.SIGKILL) for p in pids])
        with pytest.raises(WorkersLostError) as err:
            runner(SAMPLES)
        t.join()
    finally:
        runner.close()
    n = len(list(cache.glob("*.json")))
    msg = str(err.value)
    assert isinstance(err.value, AcousticsError) and "\n" not in msg     # CLI: rc 2, one line
    assert f"the {n} finished samples are cached: rerun the same command to resume" in msg
    assert 1 <= n < len(SAMPLES)
    again = SampleRunner(SlowDouble(0.3), cache_dir=cache)               # the rerun resumes
    assert again(SAMPLES) == EXPECTED
    assert again.n_cached == n and again.n_computed == len(SAMPLES) - n


def test_the_study_notes_lost_workers_in_robustness_json(monkeypatch):
    """compute_robustness copies the runner's count into robustness.json's "engine"."""
    from acoustics_casadi.studies import robustness as rr

    from helpers import load

    class Lossy(rr.SampleRunner):
        @property
        def workers_lost(self):
            return 1

    monkeypatch.setattr(rr, "SampleRunner", Lossy)
    opts = rr.RobustnessOptions(n_values=2, n_points=200, temperature_search_degC=(-10.0, 40.0),
                                temperature_tol_degC=25.0, damping_search=(0.5, 2.0),
                                damping_tol=0.75, dimension_search=(0.98, 1.02),
                                dimension_tol=0.02, position_search_m=0.05, position_tol_m=0.05,
                                n_directions=1, samples=2)
    res = rr.compute_robustness(load("paper2d"), opts).data
    assert res["engine"]["workers_lost"] == 1


ROBUST = """
[robustness]
alpha = 0.5
n_values = 2
n_points = 200
n_directions = 1
samples = 400
temperature_search_degC = [-10.0, 40.0]
temperature_tol_degC = 25.0
damping_search = [0.5, 2.0]
damping_tol = 0.75
dimension_search = [0.98, 1.02]
dimension_tol = 0.02
position_search_m = 0.05
position_tol_m = 0.05
"""


@pytest.mark.slow
def test_ctrl_c_of_a_dask_study_is_one_line(tmp_path):
    """Ctrl-C to the whole process group (as a terminal sends it) in a sweep: rc 130,
    ``interrupted`` and no worker traceback; the cache stays for the rerun, no folder."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    model = tmp_path / "m.toml"
    model.write_text((root / "models" / "paper2d.toml").read_text() + ROBUST)
    env = dict(os.environ, PYTHONPATH=str(root))
    proc = subprocess.Popen([sys.executable, "-m", "acoustics_casadi.cli.main", "robustness",
                             str(model), "--out", str(tmp_path / "out"), "--workers", "2"],
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    before = []
    for line in proc.stderr:
        if "] sweep" in line:                       # the first samples on the workers
            break
        before.append(line)
    # the seconds the workers take to start are announced (they were silent)
    assert any("] nominal: the unperturbed truth, starting 2 local Dask worker" in b
               for b in before), before
    time.sleep(2.0)
    os.killpg(proc.pid, signal.SIGINT)
    rest = proc.stderr.read()
    assert proc.wait(timeout=120) == 130
    assert "Traceback" not in rest and rest.strip().splitlines()[-1] == "interrupted", rest
    assert not (tmp_path / "out").exists()
    assert list((tmp_path / ".out.robustness-cache").glob("*.json"))
