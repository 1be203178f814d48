"""``control.hinfsyn`` called as it is (the benchmark's and tests' reference)."""

from __future__ import annotations

import control

__all__ = ["hinfsyn_reference"]


def hinfsyn_reference(gp):
    """``control.hinfsyn(gp.sys, gp.ny, gp.nu)``: ``(K, CL, gam, rcond)``.

    Its gamma is SLICOT's own estimate, not necessarily the achieved norm.
    """
    return control.hinfsyn(gp.sys, gp.ny, gp.nu)
