"""C code of a discrete controller: a CasADi step function and a plain C SOS routine.

``controller.c`` / ``controller.h`` hold

* ``<prefix>_step``: CasADi's generated code of one controller step
  ``(x, y) -> (x_next, u)`` with ``x_next = A x + B y``, ``u = C x + D y`` (``casadi_real`` is
  ``double``), called the CasADi way (``arg = {x, &y}``, ``res = {x_next, &u}``, no work arrays
  needed beyond the sizes ``<prefix>_step_SZ_*``);
* ``<prefix>_sos_double`` and ``<prefix>_sos_float``: the cascade of second-order sections
  (transposed direct form II) on one sample, with the coefficient tables in ``double`` and
  ``float`` and a state array ``s[<PREFIX>_SOS_N][2]`` the caller zeroes before the first sample.

The header documents the calls. Compile with e.g. ``cc -O2 -ffp-contract=off -c controller.c``
(``-ffp-contract=off`` keeps the float results identical to the reference simulation).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from acoustics_casadi.implement.discrete_system import DiscreteSystem

__all__ = ["step_function", "generate_c", "c_signatures"]


def step_function(K: DiscreteSystem, name="controller_step") -> ca.Function:
    """CasADi ``Function`` ``(x, y) -> (x_next, u)`` of one step of ``K``.

    Parameters
    ----------
    K : DiscreteSystem
        ``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]``.
    name : str
        The function's (and the generated C symbol's) name.
    """
    x = ca.SX.sym("x", K.order)
    y = ca.SX.sym("y", K.B.shape[1])
    xn = ca.mtimes(ca.DM(K.A), x) + ca.mtimes(ca.DM(K.B), y)
    u = ca.mtimes(ca.DM(K.C), x) + ca.mtimes(ca.DM(K.D), y)
    return ca.Function(name, [x, y], [xn, u], ["x", "y"], ["x_next", "u"])


def c_signatures(prefix="controller") -> dict:
    """The C function names and signatures of :func:`generate_c` (for ``export.json``)."""
    P = prefix.upper()
    return {
        f"{prefix}_step": "int {p}_step(const casadi_real** arg, casadi_real** res, "
                          "casadi_int* iw, casadi_real* w, int mem)".format(p=prefix),
        f"{prefix}_sos_double": f"double {prefix}_sos_double(double x, double s[{P}_SOS_N][2])",
        f"{prefix}_sos_float": f"float {prefix}_sos_float(float x, float s[{P}_SOS_N][2])",
    }


def _table(sos, ctype, prefix):
    # float: the float32-rounded value, printed with enough digits to round-trip
    if ctype == "double":
        def fmt(v):
            return "%.17e" % v
    else:
        def fmt(v):
            return "%.9ef" % float(np.float32(v))
    rows = ",\n".join("    {" + ", ".join(fmt(v) for v in (r[0], r[1], r[2], r[4], r[5])) + "}"
                      for r in np.asarray(sos, dtype=float))
    return (f"static const {ctype} {prefix}_sos_{ctype}_c[{prefix.upper()}_SOS_N][5] = {{\n"
            f"{rows}\n}};\n")


def _sos_c(sos, prefix):
    body = []
    for ctype in ("double", "float"):
        body.append(_table(sos, ctype, prefix))
        body.append(f"""
{ctype} {prefix}_sos_{ctype}({ctype} x, {ctype} s[{prefix.upper()}_SOS_N][2]) {{
  int i;
  for (i = 0; i < {prefix.upper()}_SOS_N; ++i) {{
    const {ctype}* c = {prefix}_sos_{ctype}_c[i];
    {ctype} y = c[0] * x + s[i][0];
    s[i][0] = c[1] * x - c[3] * y + s[i][1];
    s[i][1] = c[2] * x - c[4] * y;
    x = y;
  }}
  return x;
}}
""")
    return "\n/* ---- cascade of second-order sections (transposed direct form II) ---- */\n" \
           + "".join(body)


def _generated_size(header: str, name: str, fallback: int) -> int:
    """The work-array size the generated code defines (``#define NAME n``): the generated C keeps
    its temporaries in local variables, so it can need less than the Function's virtual machine
    (``Function.sz_w()``)."""
    import re

    m = re.search(rf"^#define {re.escape(name)} (\d+)\s*$", header, re.M)
    return int(m.group(1)) if m else int(fallback)


def _header_doc(K, sos, prefix, fs_hz, latency, sz_iw=0, sz_w=0):
    P = prefix.upper()
    return f"""/* {prefix}.h -- discrete feedback controller u = K y (acoustics_casadi export).
 *
 * Sample rate {fs_hz:g} Hz (period {1.0 / fs_hz:.9g} s), loop latency {latency} sample(s): the output
 * computed from microphone sample k goes to the loudspeaker's hold at sample k + {latency}.
 * Input y: microphone pressure, Pa. Output u: control source strength, 1/s (SI units).
 *
 * State space (order {K.order}):   x[k+1] = A x[k] + B y[k],   u[k] = C x[k] + D y[k]
 *   int {prefix}_step(const casadi_real** arg, casadi_real** res, casadi_int* iw,
 *                     casadi_real* w, int mem);
 *   arg[0] = x ({K.order} values), arg[1] = &y; res[0] = x_next ({K.order} values), res[1] = &u;
 *   iw, w: work arrays of {prefix}_step_SZ_IW ({sz_iw}) and {prefix}_step_SZ_W ({sz_w}) elements
 *   (a null pointer when the size is 0); mem = 0. Returns 0.
 *   Start from x = 0; copy x_next into x after each call.
 *
 * Cascade of {sos.shape[0]} second-order sections (the same transfer function):
 *   double {prefix}_sos_double(double x, double s[{P}_SOS_N][2]);
 *   float  {prefix}_sos_float(float x, float s[{P}_SOS_N][2]);
 *   One call per sample: x = microphone sample, returns u. s: section states, zeroed once at
 *   start; sections b0 + b1 z^-1 + b2 z^-2 over 1 + a1 z^-1 + a2 z^-2, gain in section 0.
 */
#define {P}_SOS_N {sos.shape[0]}
#define {P}_ORDER {K.order}
#define {P}_FS_HZ {fs_hz:.17g}
#define {P}_LATENCY {latency}
"""


def generate_c(K: DiscreteSystem, sos, out_dir, prefix="controller", fs_hz=None, latency=0):
    """Write ``<prefix>.c`` and ``<prefix>.h`` into ``out_dir``.

    Parameters
    ----------
    K : DiscreteSystem
        The discrete controller.
    sos : (n, 6) ndarray
        Its cascade (:func:`acoustics_casadi.implement.sos.ss_to_sos`).
    out_dir : path-like
        Existing folder.
    prefix : str
        File stem and C symbol prefix (a C identifier).
    fs_hz : float, optional
        Sample rate for the header (default ``1 / K.dt``), Hz.
    latency : int
        Loop latency for the header, samples.

    Returns
    -------
    (Path, Path)
        The ``.c`` and ``.h`` files.
    """
    if not prefix.isidentifier():
        raise ValueError(f"prefix must be a C identifier, got {prefix!r}")
    out = Path(out_dir)
    fs_hz = 1.0 / K.dt if fs_hz is None else fs_hz
    f = step_function(K, f"{prefix}_step")
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{prefix}.c", {"with_header": True, "casadi_real": "double"})
        cg.add(f)
        cg.generate(str(Path(tmp)) + "/")
        code = (Path(tmp) / f"{prefix}.c").read_text()
        head = (Path(tmp) / f"{prefix}.h").read_text()
    P = prefix.upper()
    guard_open = f"#ifndef {P}_H\n#define {P}_H\n"
    decl = (f"double {prefix}_sos_double(double x, double s[{P}_SOS_N][2]);\n"
            f"float {prefix}_sos_float(float x, float s[{P}_SOS_N][2]);\n")
    tail = "#ifdef __cplusplus\n} /* extern \"C\" */\n#endif"
    if tail not in head:
        raise RuntimeError("unexpected CasADi header layout")
    head = head.replace(tail, decl + tail)
    doc = _header_doc(K, sos, prefix, fs_hz, latency, _generated_size(head, f"{prefix}_step_SZ_IW", f.sz_iw()),
                      _generated_size(head, f"{prefix}_step_SZ_W", f.sz_w()))
    head = guard_open + doc + head + f"\n#endif /* {P}_H */\n"
    code = code.replace("#include <math.h>", f"#include <math.h>\n#define {P}_SOS_N {sos.shape[0]}", 1)
    code += _sos_c(sos, prefix)
    c_path, h_path = out / f"{prefix}.c", out / f"{prefix}.h"
    c_path.write_text(code)
    h_path.write_text(head)
    return c_path, h_path
