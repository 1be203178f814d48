"""Preload of the local Dask workers: they ignore SIGINT.

Ctrl-C in a terminal goes to the whole process group; the workers would each die with a
traceback. Ignoring it leaves the interrupt to the client, which shuts the cluster down
(:class:`~acoustics_casadi.analysis.sweep_engine.SampleRunner`).
"""

from __future__ import annotations

import signal
import threading

__all__ = ["dask_setup"]


def dask_setup(worker=None):
    """Called by Dask in each worker process as it starts."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
