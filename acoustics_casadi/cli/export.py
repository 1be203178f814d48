"""The ``export`` subcommand: a run's H-infinity design as a controller a DSP can run.

``acoustics-casadi export RUN_DIR --controller NAME --fs HZ --latency SAMPLES
[--order N | --auto-order] [--route design-discrete|discretise] --out DIR``

Reads ``RUN_DIR/results.json``, ``RUN_DIR/systems/generalized_plant_<NAME>.npz`` (the design's
generalized plant: alpha and the weights), ``RUN_DIR/systems/truth_plant.npz`` (the truth model)
and the model file (``RUN_DIR/model.toml``, else ``--model``, else results.json's
``model_file``) for the weights' orders and cut-offs. The controller is designed again for the
sample rate and the loop delay (route ``discretise``: continuous with a Pade delay, then Tustin
prewarped at mode 1; ``design-discrete``: for the sampled plant with the exact delay), reduced,
and verified in the sampled loop with the truth model; see :mod:`acoustics_casadi.implement`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


from acoustics_casadi.core.errors import InputError

__all__ = ["add_parser", "run_export", "load_run"]


class RunFolderError(InputError):
    """A run folder that lacks what the export needs."""


def add_parser(subparsers):
    """Register ``export`` on an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "export", help="a run's H-infinity design as a DSP controller (discrete, reduced, SOS, C)",
        description="Design the run's controller again for a sample rate and a loop delay, reduce "
                    "its order, write it as a discrete state space, second-order sections and C "
                    "code, and verify the sampled loop with the truth model (export.json, "
                    "report.md).")
    p.add_argument("run_dir", metavar="RUN_DIR", help="folder written by `acoustics-casadi run`")
    p.add_argument("--controller", required=True, metavar="NAME",
                   help="controller name in results.json, e.g. hinf_alpha0.5")
    p.add_argument("--fs", required=True, type=float, metavar="HZ", help="sample rate, Hz")
    p.add_argument("--latency", required=True, type=int, metavar="SAMPLES",
                   help="samples from the microphone sample to the loudspeaker's hold (>= 0)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--order", type=int, metavar="N", help="controller order (balanced truncation)")
    g.add_argument("--auto-order", action="store_true",
                   help="lowest order within 0.5 dB (mode 1) and +0.5 dB (above mode 8) of the "
                        "full order")
    p.add_argument("--route", choices=["discretise", "design-discrete"], default="discretise",
                   help="discretise: continuous design with a Pade delay, then Tustin (default); "
                        "design-discrete: design for the sampled plant")
    p.add_argument("--pade-order", type=int, default=3, help="Pade order (route discretise)")
    p.add_argument("--method", choices=["tustin", "zoh"], default="tustin",
                   help="discretisation of the controller (route discretise)")
    p.add_argument("--model", metavar="FILE", help="model file, when RUN_DIR has no model.toml")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="export folder (new, empty, or an earlier export)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run_export)
    return p


def _npz(path):
    if not path.is_file():
        raise RunFolderError(f"{str(path)!r} is missing: RUN_DIR must be a folder written by "
                             "`acoustics-casadi run`")
    import numpy as np

    d = np.load(path)
    return {k: d[k] for k in d.files}


def _floats(values):
    import numpy as np

    return np.asarray(values, dtype=float)


def load_run(run_dir, controller, model=None):
    """What the export needs from a run folder.

    Parameters
    ----------
    run_dir : path-like
    controller : str
        Name in results.json.
    model : path-like, optional
        Model file (default: ``run_dir/model.toml`` or results.json's ``model_file``).

    Returns
    -------
    dict
        ``gp``, ``truth``, ``entry`` (results.json's controller), ``results``, ``cfg``.
    """
    import control

    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.implement.sampled import RoomSystem
    from acoustics_casadi.synthesis import weights
    from acoustics_casadi.synthesis.generalized import GeneralizedPlant

    run = Path(run_dir)
    try:
        results = json.loads((run / "results.json").read_text())
    except OSError as exc:
        raise RunFolderError(f"no results.json in {str(run)!r}: RUN_DIR must be a folder written "
                             "by `acoustics-casadi run`") from exc
    names = [c["name"] for c in results.get("controllers", [])]
    if controller not in names:
        raise RunFolderError(f"no controller named {controller!r} in the run; it has {names}")
    entry = results["controllers"][names.index(controller)]
    if entry.get("kind") != "hinf":
        raise RunFolderError(f"{controller!r} is a {entry.get('kind')} controller: the export "
                             f"designs H-infinity controllers again for the sample rate; choose "
                             f"one of {[n for n in names if n.startswith('hinf')]}")
    candidates = [run / "model.toml", model, results.get("model_file")]
    path = next((Path(p) for p in candidates if p is not None and Path(p).is_file()), None)
    if path is None:
        raise RunFolderError("the weights are read from the model file: RUN_DIR has no "
                             "model.toml and results.json's model_file is missing; pass --model")
    cfg = load_model(path)
    g = _npz(run / "systems" / f"generalized_plant_{controller}.npz")
    sig = results["signals"]
    nu, ny = len(sig["controls"]), len(sig["sensors"])
    gp = GeneralizedPlant.from_statespace(control.ss(g["A"], g["B"], g["C"], g["D"]), ny, nu,
                                          alpha=entry["alpha"])
    gp.info = _partition(g, cfg, results, weights)
    t = _npz(run / "systems" / "truth_plant.npz")
    ins = [str(s) for s in t["input_names"]]
    outs = [str(s) for s in t["output_names"]]
    ns = len(sig["sensors"])
    truth = RoomSystem(A=t["A"], B=t["B"], Cp=t["C"][:ns], Ce=t["C"][ns:], source_names=ins,
                       sensor_names=outs[:ns],
                       frequencies_hz=_floats(results["truth_frequencies_hz"]))
    coupled = bool(results.get("transducers"))          # volts to volts: the coupled plant's names
    return {"gp": gp, "truth": truth, "entry": entry, "results": results, "cfg": cfg,
            "W_s_cutoff_hz": float(cfg.weights.performance.cutoff_hz), "model_path": str(path),
            "control": ins[-1] if coupled else sig["controls"][0],
            "sensor": outs[0] if coupled else sig["sensors"][0], "coupled": coupled}


def _partition(g, cfg, results, weights):
    """The generalized plant's state partition ``x_a, x_s, x_p``: from the state names the run
    wrote, else (older run folders) from the model file's weights and the nominal modes."""
    names = [str(s) for s in g.get("state_names", [])]
    nx = g["A"].shape[0]
    if len(names) == nx and all(n[:3] in ("x_a", "x_s", "x_p") for n in names):
        idx = {p: [i for i, n in enumerate(names) if n.startswith(p)] for p in ("x_a", "x_s", "x_p")}
        if all(v and v == list(range(v[0], v[-1] + 1)) for v in idx.values()):
            return {p: slice(v[0], v[-1] + 1) for p, v in idx.items()}
    if cfg.weights.actuator.kind == "measured" or results.get("transducers"):
        raise RunFolderError("the generalized plant file has no state partition (a run folder of "
                             "an older version): run the model again")
    W_a = weights.from_config(cfg.weights.actuator)
    W_s = weights.from_config(cfg.weights.performance)
    nu = len(results["signals"]["controls"])
    n_modes = results["nominal"]["n_modes"]
    nxa, nxs = W_a.nstates * nu, W_s.nstates * 2 * n_modes
    if nx != nxa + nxs + 2 * n_modes:
        raise RunFolderError(f"the generalized plant has {nx} states but the model file's weights "
                             f"and {n_modes} nominal modes give {nxa + nxs + 2 * n_modes}: the "
                             f"model file is not the run's; pass the right --model")
    return {"x_a": slice(0, nxa), "x_s": slice(nxa, nxa + nxs), "x_p": slice(nxa + nxs, nx)}


def run_export(args) -> int:
    """Carry out ``export``; returns the exit code (0 on success)."""
    from acoustics_casadi.implement.export import BARE_UNITS, VOLT_UNITS, export_design

    if args.order is not None and args.order < 1:
        raise InputError(f"--order must be >= 1, got {args.order}")
    r = load_run(args.run_dir, args.controller, args.model)
    res, cfg = r["results"], r["cfg"]
    sig = res["signals"]
    if len(sig["controls"]) != 1 or len(sig["sensors"]) != 1:
        raise RunFolderError("the export handles one loudspeaker and one microphone; this run "
                             f"has {len(sig['controls'])} and {len(sig['sensors'])}")
    entry = r["entry"]
    ref = {k: entry.get(k) for k in ("stable_with_truth", "reduction_db_at_mode1",
                                     "max_increase_db_above_mode8", "max_reduction_db_below_mode7",
                                     "decay_time_60db_s", "order", "gamma")}
    zeta = cfg.truth.modal_ratio if cfg.truth.modal_ratio is not None else 0.01
    impl, info = export_design(
        r["gp"], r["truth"], args.out, args.fs, args.latency, controller_name=args.controller,
        continuous_reference=ref, extra={"run_dir": str(Path(args.run_dir).absolute()),
                                         "model_file": r["model_path"]},
        route=args.route, order=args.order, auto_order=args.auto_order,
        primary=sig["primary"], control=r["control"], sensor=r["sensor"],
        units=VOLT_UNITS if r["coupled"] else BARE_UNITS,
        nominal_freqs_hz=res["nominal_frequencies_hz"], ws_cutoff=r["W_s_cutoff_hz"],
        pade_order=args.pade_order, method=args.method, f_max_hz=cfg.spectra.f_max_hz,
        zeta=zeta, duration_s=cfg.simulation.duration_s,
        hinf_kwargs={"rtol": cfg.hinf.gamma_rtol} | (
            {"suboptimal": cfg.hinf.suboptimal} if args.route == "discretise" else {}))
    if not args.quiet:
        m = info["metrics"]
        print(f"wrote {args.out}: order {info['order']} ({info['sos_sections']} sections), "
              f"fs {info['fs_hz']:g} Hz, latency {info['latency_samples']}, route {info['route']}; "
              f"sampled loop with the truth model: stable {m['stable_with_truth']}, mode 1 "
              f"{m['reduction_db_at_mode1']:.2f} dB (continuous "
              f"{ref['reduction_db_at_mode1']:.2f} dB), above mode 8 "
              f"{m['max_increase_db_above_mode8']:+.2f} dB "
              f"({info['timings_s']['export_total']:.1f} s)", file=sys.stderr)
    return 0
