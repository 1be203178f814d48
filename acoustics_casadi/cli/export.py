"""The ``export`` subcommand: a run's design as a controller a DSP can run.

``acoustics-casadi export RUN_DIR --controller NAME --fs HZ --latency SAMPLES
[--order N | --auto-order] [--route design-discrete|discretise] --out DIR``

Reads ``RUN_DIR/results.json``, ``RUN_DIR/systems/generalized_plant_<NAME>.npz`` (the design's
generalized plant: alpha and the weights), ``RUN_DIR/systems/truth_plant.npz`` (the truth model)
and the model file (``RUN_DIR/model.toml``, else ``--model``, else results.json's
``model_file``) for the weights' orders and cut-offs. Which designs can be exported says the
design registry (:attr:`acoustics_casadi.synthesis.designs.DesignKind.exportable`). An
H-infinity design is designed again for the sample rate and the loop delay (route
``discretise``: continuous with a Pade delay, then Tustin prewarped at mode 1;
``design-discrete``: for the sampled plant with the exact delay); a design without a
generalized plant (direct collocated feedback, LQG) is taken as the run made it
(``RUN_DIR/systems/NAME.npz``), reduced by balanced truncation and discretised (route
``discretise`` only). Either is verified in the sampled loop with the truth model; see
:mod:`acoustics_casadi.implement`.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path


from acoustics_casadi.cli.errors import CLIError

__all__ = ["add_parser", "run_export", "load_run"]


def add_parser(subparsers):
    """Register ``export`` on an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "export", help="a run's design as a DSP controller (discrete, reduced, SOS, C)",
        description="Design the run's H-infinity controller again for a sample rate and a loop "
                    "delay (or take a controller designed without a generalized plant), reduce "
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
                   help="lowest order within 0.5 dB (mode 1) and +0.5 dB (residual band, from "
                        "truth mode n + 1 of an n-mode nominal model) of the full order")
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
        raise CLIError(f"{str(path)!r} is missing: RUN_DIR must be a folder written by "
                       "`acoustics-casadi run`")
    import numpy as np  # deferred: the parser starts without scientific imports

    d = np.load(path)
    return {k: d[k] for k in d.files}


def _exportable(results, entry, controller):
    """The design kind of ``entry`` from the registry; refuses a kind the export cannot use."""
    from acoustics_casadi.synthesis.designs import SynthesisError, kind, kinds  # deferred: the parser starts without scientific imports

    try:
        k = kind(entry.get("kind"))
    except SynthesisError as exc:
        raise CLIError(f"{controller!r}: {exc}") from None
    if not k.exportable:
        ok = {x.name for x in kinds() if x.exportable}
        raise CLIError(
            f"{controller!r} is a {entry.get('kind')} controller ({k.title}), which the export "
            f"cannot put on a DSP; choose one of "
            f"{[c['name'] for c in results.get('controllers', []) if c.get('kind') in ok]}")
    return k


def _signals_of(d, results, coupled):
    """The channels of a plant file (``systems/nominal_plant.npz``, ``truth_plant.npz``): inputs
    the primaries (disturbances) and the controls; outputs the sensors and ``e0 ..`` (energy)."""
    from acoustics_casadi.plant.modal import energy_signals  # deferred: the parser starts without scientific imports
    from acoustics_casadi.plant.signals import Signal  # deferred: the parser starts without scientific imports

    sig = results["signals"]
    prim = set(sig.get("primaries") or [sig["primary"]])
    mics = set(sig.get("sensors") or [])
    ins = [str(s) for s in d["input_names"]]
    outs = [str(s) for s in d["output_names"]]
    inputs = tuple(
        Signal(n, ("disturbance",), "1/s", "primary source strength") if n in prim else
        Signal(n, ("control",), "V", "loudspeaker voltage") if coupled else
        Signal(n, ("control",), "1/s", "control source strength") for n in ins)
    energy = [n for n in outs if re.fullmatch(r"e\d+", n)]
    e_sig = dict(zip(energy, energy_signals(len(energy))))
    outputs = []
    for n in outs:
        if n in e_sig:
            outputs.append(e_sig[n] if e_sig[n].name == n else
                           Signal(n, ("energy",), "sqrt(J)", "energy channel"))
        elif not coupled:
            outputs.append(Signal(n, ("sensor", "pressure"), "Pa", "microphone pressure"))
        elif n in mics:
            outputs.append(Signal(n, ("pressure",), "Pa", "pressure at the microphone"))
        elif n == "excursion":
            outputs.append(Signal(n, ("penalty",), "m", "cone displacement"))
        else:
            outputs.append(Signal(n, ("sensor",), "V", "microphone voltage"))
    return inputs, tuple(outputs)


def _plant_file(path, results, freqs, coupled, label):
    """A :class:`~acoustics_casadi.plant.plant.Plant` of a run's plant file."""
    import numpy as np  # deferred: the parser starts without scientific imports

    from acoustics_casadi.plant.plant import Plant  # deferred: the parser starts without scientific imports

    d = _npz(path)
    for key in ("input_names", "output_names"):
        if key not in d:
            raise CLIError(f"{str(path)!r} has no {key}: RUN_DIR must be a folder written "
                           "by `acoustics-casadi run`")
    inputs, outputs = _signals_of(d, results, coupled)
    n = d["A"].shape[0]
    return Plant(A=d["A"], B=d["B"], C=d["C"], D=d["D"], inputs=inputs, outputs=outputs,
                 modal_frequencies_hz=np.asarray(freqs, dtype=float), noise_states=slice(0, n),
                 label=label, description=str(d.get("description", "")))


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
        ``gp`` (the design's generalized plant, None for a design without one), ``controller``
        (the continuous controller of a design without a generalized plant, else None),
        ``truth`` and ``nominal`` (:class:`~acoustics_casadi.plant.plant.Plant`; ``nominal``
        None when the run has no ``systems/nominal_plant.npz``), ``kind`` (the design kind),
        ``entry`` (results.json's controller), ``results``, ``cfg``, ``W_s_cutoff_hz``,
        ``model_path``, ``coupled``.

    Examples
    --------
    What ``export`` reads back from a results folder: the truth plant, the design's controller:

    >>> import pathlib, tempfile
    >>> import acoustics_casadi as ac
    >>> from acoustics_casadi.config import parse_model
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "tiny"
    >>> _ = ac.run_model(parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... simulation = {duration_s = 0.05, n_samples = 50}'''), out, figures=False)
    >>> # the LQG controller of 3 modes and the 0 Hz mode: 2 x 3 + 1 states
    >>> run = load_run(out, "lqg")
    >>> run["kind"].name, run["gp"] is None, run["controller"].nstates, run["truth"].n_modes
    ('lqg', True, 7, 5)
    """
    import control  # deferred: the parser starts without scientific imports

    from acoustics_casadi.config.schema import load_model  # deferred: the parser starts without scientific imports
    from acoustics_casadi.persistence.files import load_system  # deferred: the parser starts without scientific imports
    from acoustics_casadi.synthesis import weights  # deferred: the parser starts without scientific imports
    from acoustics_casadi.synthesis.generalized import GeneralizedPlant, Weights  # deferred: the parser starts without scientific imports

    run = Path(run_dir)
    try:
        results = json.loads((run / "results.json").read_text())
    except OSError as exc:
        raise CLIError(f"no results.json in {str(run)!r}: RUN_DIR must be a folder written "
                       "by `acoustics-casadi run`") from exc
    names = [c["name"] for c in results.get("controllers", [])]
    if controller not in names:
        raise CLIError(f"no controller named {controller!r} in the run; it has {names}")
    entry = results["controllers"][names.index(controller)]
    k = _exportable(results, entry, controller)
    candidates = [run / "model.toml", model, results.get("model_file")]
    path = next((Path(p) for p in candidates if p is not None and Path(p).is_file()), None)
    if path is None:
        raise CLIError("the weights are read from the model file: RUN_DIR has no "
                       "model.toml and results.json's model_file is missing; pass --model")
    cfg = load_model(path)
    coupled = bool(results.get("transducers"))          # volts to volts: the coupled plant's units
    sysdir = run / "systems"
    truth = _plant_file(sysdir / "truth_plant.npz", results, results["truth_frequencies_hz"],
                        coupled, (results.get("truth") or {}).get("label", "truth"))
    nominal = None
    if (sysdir / "nominal_plant.npz").is_file():
        nominal = _plant_file(sysdir / "nominal_plant.npz", results,
                              results["nominal_frequencies_hz"], coupled,
                              (results.get("nominal") or {}).get("label", "nominal"))
    gp_file = sysdir / f"generalized_plant_{controller}.npz"
    gp, K, ws_cut = None, None, None
    if gp_file.is_file() or k.needs_weights:         # designed on the generalized plant
        g = _npz(gp_file)
        sig = results["signals"]
        nu, ny = len(sig["controls"]), len(sig["sensors"])
        gp = GeneralizedPlant.from_statespace(control.ss(g["A"], g["B"], g["C"], g["D"]), ny, nu,
                                              alpha=entry.get("alpha"))
        gp.partition = _partition(g, gp, cfg, results, weights)
        W_s = weights.from_config(cfg.weights.performance)
        gp.weights = Weights(_actuator_weight(gp), W_s)
        gp.plant = nominal
        ws_cut = float(cfg.weights.performance.cutoff_hz)
    else:                                            # a controller designed without one
        kpath = sysdir / f"{controller}.npz"
        _npz(kpath)                                  # the clear message when it is missing
        K = load_system(kpath)
    return {"gp": gp, "controller": K, "truth": truth, "nominal": nominal, "kind": k,
            "entry": entry, "results": results, "cfg": cfg, "W_s_cutoff_hz": ws_cut,
            "model_path": str(path), "coupled": coupled}


def _actuator_weight(gp):
    """``W_a`` of a generalized plant, read off its ``x_a`` block: ``(A[x_a, x_a], B2[x_a],
    C1[z1, x_a], D12[z1])`` (the block-diagonal copies of a SISO weight on several controls)."""
    import control  # deferred: the parser starts without scientific imports

    pt = gp.partition
    xa, z1 = pt.x_a, pt.z1
    return control.ss(gp.A[xa, xa], gp.B2[xa], gp.C1[z1, xa], gp.D12[z1], name="W_a")


def _partition(g, gp, cfg, results, weights):
    """The generalized plant's :class:`~acoustics_casadi.synthesis.generalized.Partition`: the
    states ``x_a, x_s, x_p`` from the state names the run wrote, else (older run folders) from
    the model file's weights and the nominal modes; the inputs and outputs from their names
    (``w1_*``, ``w2_*``, ``z1_*``, ``z2_*``, ``z3_*``), else ``w1`` one per sensor, ``z1`` one per
    control and no penalty."""
    from acoustics_casadi.synthesis.generalized import Partition  # deferred: the parser starts without scientific imports

    states = _state_partition(g, cfg, results, weights)
    ins = [str(s) for s in g.get("input_names", [])][:gp.nw]
    outs = [str(s) for s in g.get("output_names", [])][:gp.nz]

    def block(names, prefix):
        idx = [i for i, n in enumerate(names) if n.startswith(prefix)]
        return slice(idx[0], idx[-1] + 1) if idx else None

    if len(ins) == gp.nw and len(outs) == gp.nz and block(ins, "w1_") and block(outs, "z1_"):
        w1 = block(ins, "w1_")
        z1, z2 = block(outs, "z1_"), block(outs, "z2_") or slice(0, 0)
        z3 = block(outs, "z3_") or slice(gp.nz, gp.nz)
        w2 = slice(w1.stop, gp.nw)
    else:
        w1, w2 = slice(0, gp.ny), slice(gp.ny, gp.nw)
        z1, z2, z3 = slice(0, gp.nu), slice(gp.nu, gp.nz), slice(gp.nz, gp.nz)
    return Partition(w1=w1, w2=w2, z1=z1, z2=z2, z3=z3, **states)


def _state_partition(g, cfg, results, weights):
    """``x_a, x_s, x_p``: from the state names the run wrote, else (older run folders) from the
    model file's weights and the nominal modes."""
    names = [str(s) for s in g.get("state_names", [])]
    nx = g["A"].shape[0]
    if len(names) == nx and all(n[:3] in ("x_a", "x_s", "x_p") for n in names):
        idx = {p: [i for i, n in enumerate(names) if n.startswith(p)] for p in ("x_a", "x_s", "x_p")}
        if all(v and v == list(range(v[0], v[-1] + 1)) for v in idx.values()):
            return {p: slice(v[0], v[-1] + 1) for p, v in idx.items()}
    if cfg.weights.actuator.kind == "measured" or results.get("transducers"):
        raise CLIError("the generalized plant file has no state partition (a run folder of "
                       "an older version): run the model again")
    W_a = weights.from_config(cfg.weights.actuator)
    W_s = weights.from_config(cfg.weights.performance)
    nu = len(results["signals"]["controls"])
    n_modes = results["nominal"]["n_modes"]
    nxa, nxs = W_a.nstates * nu, W_s.nstates * 2 * n_modes
    if nx != nxa + nxs + 2 * n_modes:
        raise CLIError(f"the generalized plant has {nx} states but the model file's weights "
                       f"and {n_modes} nominal modes give {nxa + nxs + 2 * n_modes}: the "
                       f"model file is not the run's; pass the right --model")
    return {"x_a": slice(0, nxa), "x_s": slice(nxa, nxa + nxs), "x_p": slice(nxa + nxs, nx)}


def run_export(args) -> int:
    """Carry out ``export``; returns the exit code (0 on success).

    Examples
    --------
    ``acoustics-casadi export`` on a results folder: the exit code 0 and the export folder:

    >>> import argparse, pathlib, tempfile
    >>> import acoustics_casadi as ac
    >>> from acoustics_casadi.config import parse_model
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "tiny"
    >>> _ = ac.run_model(parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... simulation = {duration_s = 0.05, n_samples = 50}'''), out, figures=False)
    >>> parser = add_parser(argparse.ArgumentParser().add_subparsers())
    >>> run_export(parser.parse_args([str(out), "--controller", "lqg", "--fs", "8000", "--latency",
    ...                               "1", "--out", str(out.parent / "dsp"), "--quiet"]))
    0
    >>> (out.parent / "dsp" / "controller.c").is_file()
    True
    """
    from acoustics_casadi.implement.export import export_design  # deferred: the parser starts without scientific imports

    if args.order is not None and args.order < 1:
        raise CLIError(f"--order must be >= 1, got {args.order}")
    r = load_run(args.run_dir, args.controller, args.model)
    res, cfg = r["results"], r["cfg"]
    sig = res["signals"]
    if len(sig["controls"]) != 1 or len(sig["sensors"]) != 1:
        raise CLIError("the export handles one loudspeaker and one microphone; this run "
                       f"has {len(sig['controls'])} and {len(sig['sensors'])}")
    entry = r["entry"]
    ref = {k: entry.get(k) for k in ("stable_with_truth", "reduction_db_at_mode1",
                                     "max_increase_db_residual", "max_reduction_db_controlled",
                                     "decay_time_60db_s", "order", "gamma")}
    zeta = cfg.truth.modal_ratio if cfg.truth.modal_ratio is not None else 0.01
    if r["gp"] is not None:                 # designed again for the sample rate and the delay
        how = {"hinf_kwargs": {"rtol": cfg.hinf.gamma_rtol} | (
            {"suboptimal": cfg.hinf.suboptimal} if args.route == "discretise" else {})}
    else:                                   # the run's controller, reduced and discretised
        how = {"controller": r["controller"], "nominal": r["nominal"]}
    result = export_design(
        r["gp"], r["truth"], args.out, args.fs, args.latency, controller_name=args.controller,
        continuous_reference=ref, extra={"run_dir": str(Path(args.run_dir).absolute()),
                                         "model_file": r["model_path"]},
        route=args.route, order=args.order, auto_order=args.auto_order, primary=sig["primary"],
        nominal_freqs_hz=res["nominal_frequencies_hz"], n_controlled=res["nominal"]["n_modes"],
        ws_cutoff=r["W_s_cutoff_hz"],
        pade_order=args.pade_order, method=args.method, f_max_hz=cfg.spectra.f_max_hz,
        zeta=zeta, duration_s=cfg.simulation.duration_s, **how)
    if not args.quiet:
        m, impl = result.metrics, result.implementation

        def db(v, spec=".2f"):
            return "-" if v is None or not math.isfinite(v) else format(v, spec)
        print(f"wrote {args.out}: order {result.order} ({result.sos_sections} sections), "
              f"fs {impl.fs_hz:g} Hz, latency {impl.latency}, route {impl.route}; "
              f"sampled loop with the truth model: stable {bool(m.stable_with_truth)}, mode 1 "
              f"{db(m.reduction_db_at_mode1)} dB (continuous "
              f"{db(ref['reduction_db_at_mode1'])} dB), residual band "
              f"{db(m.max_increase_db_residual, '+.2f')} dB "
              f"({result.timings_s['export_total']:.1f} s)", file=sys.stderr)
    return 0
