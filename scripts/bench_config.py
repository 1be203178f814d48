"""Model-file validation speed: load + validate every models/*.toml, and refuse bad variants.

Prints the import time of :mod:`acoustics_casadi.config`, the mean load time of each model file
and the time to refuse each of the issue's bad inputs (a typo in a weight filter's kind, a negative
cut-off, a one-interval source box in a 2-D room, a 1-D sensor position, mesh keys under a
rectangle), with the one-line message. Usage::

    python scripts/bench_config.py [--repeat N]
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _bad_variants(data: dict) -> dict:
    """name -> TOML data of the paper model with one bad value."""
    import copy

    out = {}

    def variant(name, edit):
        d = copy.deepcopy(data)
        edit(d)
        out[name] = d

    variant("weight kind typo", lambda d: d["weights"]["actuator"].update(kind="chebychev1_highpass"))
    variant("cutoff_hz = -500", lambda d: d["weights"]["performance"].update(cutoff_hz=-500.0))
    variant("1-interval box in 2-D", lambda d: d["sources"][0].update(box=[[0.0, 0.1167]]))
    variant("1-D sensor position", lambda d: d["sensors"][0].update(position=[1.3]))
    variant("file/height under a rectangle", lambda d: d["geometry"].update(file="x.msh",
                                                                            height=2.0))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=50, help="loads per file (default 50)")
    args = ap.parse_args(argv)

    t = time.perf_counter()
    from acoustics_casadi.config import load_model, parse_model
    from acoustics_casadi.config.errors import ConfigError
    print(f"import acoustics_casadi.config: {1e3 * (time.perf_counter() - t):.0f} ms")

    for path in sorted((ROOT / "models").glob("*.toml")):
        t = time.perf_counter()
        for _ in range(args.repeat):
            load_model(path)
        print(f"{path.name:18s} load + validate {1e3 * (time.perf_counter() - t) / args.repeat:6.2f} ms")

    import tomli_w

    data = tomllib.loads((ROOT / "models" / "paper2d.toml").read_text())
    for name, bad in _bad_variants(data).items():
        text = tomli_w.dumps(bad)
        t = time.perf_counter()
        try:
            parse_model(text, "paper2d-variant.toml")
            msg = "ACCEPTED (a defect)"
        except ConfigError as exc:
            msg = str(exc)
        print(f"{name:30s} refused in {1e3 * (time.perf_counter() - t):5.2f} ms: {msg}")


if __name__ == "__main__":
    main()
