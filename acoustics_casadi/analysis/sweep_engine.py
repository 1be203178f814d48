"""Evaluate many independent samples: serially or on Dask workers, cached per sample on disk.

:class:`SampleRunner` turns an evaluator (a picklable callable ``evaluator(sample) -> dict`` with
a ``fingerprint()`` method, e.g. :class:`~acoustics_casadi.analysis.robustness.LoopEvaluator`)
into ``runner(samples) -> results`` (same order as ``samples``):

* ``scheduler=None, n_workers=0``: in this process;
* ``n_workers=k``: a ``dask.distributed.LocalCluster`` of ``k`` single-threaded worker
  processes on the loopback interface, started on first use and closed by :meth:`close`;
* ``scheduler="tcp://host:port"``: an existing Dask scheduler (its workers need this package).

Every sample's result is a pure function of the evaluator and the sample (samples carry their
own random draws), so the results do not depend on the engine or the number of workers. With
``cache_dir`` each result is written to ``<cache_dir>/<key>.json``, ``key`` the SHA-256 of the
evaluator's fingerprint and the sample; an interrupted sweep run again computes only the samples
without a file. A progress bar (tqdm, on stderr) counts the samples unless ``quiet`` or stderr is
not a terminal (a log file gets no bar).

On Dask, workers may die: tasks are retried, the evaluator is sent again when every copy is
gone, the workers lost are counted (:attr:`SampleRunner.workers_lost`), and when no worker can be
had :class:`~acoustics_casadi.analysis.dask_engine.WorkersLostError` says the finished samples
are cached and the same command resumes (:mod:`acoustics_casadi.analysis.dask_engine`).
"""

from __future__ import annotations

import json
import logging
import os
import sys
import tempfile
from pathlib import Path

from acoustics_casadi.analysis.dask_engine import WORKER_PRELOAD, WorkersLostError, run_samples
from acoustics_casadi.analysis.robustness import AnalysisError, fingerprint
from acoustics_casadi.core.atomic import write_error
from acoustics_casadi.core.signals import checkpoint
from acoustics_casadi.core.threads import blas_threads

__all__ = ["SampleRunner", "sample_key", "dask_available", "WorkersLostError"]


def dask_available() -> bool:
    """Whether ``dask.distributed`` is installed (``pip install 'acoustics_casadi[sweeps]'``)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def sample_key(evaluator_fp: str, sample) -> str:
    """The cache key of one sample (hex SHA-256)."""
    return fingerprint({"evaluator": evaluator_fp, "sample": sample})


def _run_one(evaluator, sample):
    """Worker side: one sample with a single BLAS thread (the workers share the cores)."""
    with blas_threads(1):
        return evaluator(sample)


def _write_atomic(path: Path, obj):
    """Write one cache file (a full disk is one clear error; no half file is left)."""
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(obj, fh, allow_nan=True)
        os.replace(tmp, path)
    except OSError as exc:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        raise write_error(exc, path) from exc


class SampleRunner:
    """``runner(samples) -> results`` on the chosen engine, with a per-sample disk cache.

    Parameters
    ----------
    evaluator : callable
        ``evaluator(sample) -> dict`` (JSON-able), picklable, with ``fingerprint() -> str``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``).
    n_workers : int
        0: serial in this process; ``k >= 1``: a local Dask cluster of ``k`` processes.
    cache_dir : str or Path, optional
        Folder of the per-sample result files (created).
    quiet : bool
        No progress bar.
    retries : int
        Dask: how often a task that raised is run again (a task whose worker died is run again
        by the scheduler in any case).
    worker_timeout_s : float
        Dask: how long to wait with no worker at all before :class:`WorkersLostError`.
    """

    def __init__(self, evaluator, scheduler: str | None = None, n_workers: int = 0,
                 cache_dir=None, quiet: bool = True, retries: int = 2,
                 worker_timeout_s: float = 60.0):
        if int(n_workers) != n_workers or n_workers < 0:
            raise AnalysisError(f"n_workers must be an integer >= 0, got {n_workers!r}")
        if (scheduler or n_workers) and not dask_available():
            raise AnalysisError("distributed sweeps need dask.distributed: pip install "
                                  "'dask[distributed]' (the 'sweeps' extra of acoustics_casadi)")
        self.evaluator = evaluator
        self.scheduler = scheduler
        self.n_workers = int(n_workers)
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        if self.cache_dir is not None:
            try:
                self.cache_dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise write_error(exc, self.cache_dir) from exc
        self.quiet = quiet
        self.retries = int(retries)
        self.worker_timeout_s = float(worker_timeout_s)
        self.lost = set()                                  # addresses of workers that left
        self.bar_min = 5                                   # single bisection steps get no bar
        self.fp = evaluator.fingerprint()
        self.n_computed = 0
        self.n_cached = 0
        self._client = None
        self._cluster = None
        self._ev_future = None

    # ------------------------------------------------------------------ engine
    def _get_client(self):
        if self._client is None:
            from distributed import Client, LocalCluster

            if self.scheduler:
                self._client = Client(self.scheduler)
            else:
                # silence_logs: a worker's heartbeat racing the shutdown logs a traceback
                self._cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1,
                                             processes=True, host="127.0.0.1",
                                             dashboard_address=None,
                                             silence_logs=logging.CRITICAL,
                                             preload=[WORKER_PRELOAD])
                self._client = Client(self._cluster)
        return self._client

    @property
    def workers_lost(self) -> int:
        """How many Dask workers left while samples were computed."""
        return len(self.lost)

    def close(self):
        """Shut down the local cluster (if one was started) and the client (Ctrl-C and SIGTERM
        are held back until they are down)."""
        from acoustics_casadi.core.signals import interrupts_deferred

        self._ev_future = None
        with interrupts_deferred():
            if self._client is not None:
                self._client.close()
                self._client = None
            if self._cluster is not None:
                self._cluster.close()
                self._cluster = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------ cache
    def _path(self, key):
        return self.cache_dir / f"{key}.json" if self.cache_dir is not None else None

    def _cached(self, key):
        path = self._path(key)
        if path is None or not path.exists():
            return None
        try:
            return json.loads(path.read_text(encoding="utf-8"))["result"]
        except (OSError, ValueError, KeyError):
            return None                                    # a damaged file is recomputed

    def _store(self, key, sample, result):
        path = self._path(key)
        if path is not None:
            _write_atomic(path, {"sample": sample, "result": result})

    # ------------------------------------------------------------------ run
    def __call__(self, samples: list) -> list:
        samples = list(samples)
        keys = [sample_key(self.fp, s) for s in samples]
        results = [None] * len(samples)
        todo = []
        for i, k in enumerate(keys):
            r = self._cached(k)
            if r is None:
                todo.append(i)
            else:
                results[i] = r
                self.n_cached += 1
        bar = None
        if not self.quiet and len(todo) >= self.bar_min and _is_terminal(sys.stderr):
            from tqdm import tqdm

            bar = tqdm(total=len(samples), initial=len(samples) - len(todo), unit="sample",
                       file=sys.stderr, leave=False)
        try:
            if self.scheduler or self.n_workers:
                self._run_dask(samples, keys, todo, results, bar)
            else:
                for i in todo:
                    results[i] = _run_one(self.evaluator, samples[i])
                    self._store(keys[i], samples[i], results[i])
                    self.n_computed += 1
                    checkpoint()          # a Ctrl-C that CasADi swallowed in this sample
                    if bar is not None:
                        bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        return results

    def _run_dask(self, samples, keys, todo, results, bar):
        run_samples(self, self._get_client(), samples, keys, todo, results, bar)


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
