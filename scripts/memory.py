"""Resident-memory readings for the benchmark scripts (Linux ``/proc/self``).

``reset_peak()`` resets the peak resident set (``VmHWM``) so that the peak of one stage can be
measured; ``status_kb(key)`` reads one ``/proc/self/status`` field in kB (None where unavailable).
"""

from __future__ import annotations


def status_kb(key: str) -> int | None:
    """A field of ``/proc/self/status`` (``VmRSS``, ``VmHWM``, ...) in kB, or None."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def reset_peak() -> bool:
    """Reset the peak RSS (VmHWM) of this process; False where the kernel does not allow it."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False
