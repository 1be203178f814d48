"""Export of paper2d's default design as a DSP controller: the time of ``export_design``.

Issue 9: "Export of paper2d's default design in under 5 s". Timed: the whole
:func:`acoustics_casadi.implement.export.export_design` at fs = 4 kHz, latency 1 sample, order 16
(route ``discretise``): the design with the Pade delay, the reduction, the sampled-loop checks
with the 51-mode truth model, the SOS cascade, the C code, the Bode plot and the files; then the
same with ``auto_order``. The FEM, modes and truth model (the run's work) are built before the
clock starts. Prints the times and ``uptime`` (the machine's load).

Usage::

    .venv/bin/python scripts/bench_export.py [--fs 4000] [--latency 1] [--order 16]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from dsp_tables import paper2d  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fs", type=float, default=4000.0)
    ap.add_argument("--latency", type=int, default=1)
    ap.add_argument("--order", type=int, default=16)
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    from acoustics_casadi.implement.export import export_design

    cfg, gp, truth = paper2d()
    common = dict(f_max_hz=cfg.spectra.f_max_hz, duration_s=cfg.simulation.duration_s,
                  hinf_kwargs={"rtol": cfg.hinf.gamma_rtol, "suboptimal": cfg.hinf.suboptimal})
    for label, kw in ((f"order {args.order}", {"order": args.order}),
                      ("auto order", {"auto_order": True})):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            result = export_design(gp, truth, Path(tmp) / "dsp", args.fs, args.latency,
                                   controller_name=f"hinf_alpha{gp.alpha:g}", **common, **kw)
            dt = time.perf_counter() - t
        m = result.metrics
        steps = ", ".join(f"{k} {v:.2f}" for k, v in result.timings_s.items() if k != "total")
        print(f"export ({label}): {dt:.2f} s (target < 5 s) -- order {result.order}, "
              f"{result.sos_sections} sections, mode 1 {m.reduction_db_at_mode1:.2f} dB, "
              f"residual band {m.max_increase_db_residual:+.2f} dB, stable "
              f"{bool(m.stable_with_truth)}; steps (s): {steps}")
    print("uptime:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
