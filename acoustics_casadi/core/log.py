"""The package's logger: ``logging.getLogger("acoustics_casadi")``.

Warnings of a run (:meth:`acoustics_casadi.core.progress.Progress.warning`) are logged here at
level WARNING, with the warning's category as ``record.category``; the package adds only a
``NullHandler`` (the application decides where records go), so nothing is printed twice.
"""

from __future__ import annotations

import logging

__all__ = ["LOGGER_NAME", "logger", "log_warning"]

LOGGER_NAME = "acoustics_casadi"

logger = logging.getLogger(LOGGER_NAME)
logger.addHandler(logging.NullHandler())


def log_warning(category: str, message: str):
    """Log one warning of a run (``category``: e.g. ``increase``, ``unstable_with_truth``).

    Parameters
    ----------
    category : str
    message : str
    """
    logger.warning("%s: %s", category, message, extra={"category": category})
