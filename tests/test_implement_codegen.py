"""The generated C compiled with the system compiler and run on a test signal: the CasADi step
function and the SOS routines against the Python simulations."""

import shutil
import subprocess

import numpy as np
import pytest

from test_implement_case import FS, paper_order16_tustin, simulate_ss

from acoustics_casadi.implement.codegen import generate_c, step_function
from acoustics_casadi.implement.sos import sos_filter, ss_to_sos

CC = shutil.which("cc")

DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "controller.h"

int main(void) {
  int n, k, i;
  if (scanf("%d", &n) != 1) return 1;
  double x[CONTROLLER_ORDER] = {0}, xn[CONTROLLER_ORDER], y, u;
  double sd[CONTROLLER_SOS_N][2] = {{0}};
  float sf[CONTROLLER_SOS_N][2] = {{0}};
  casadi_int iw[controller_step_SZ_IW + 1];
  casadi_real w[controller_step_SZ_W + 1];
  for (k = 0; k < n; ++k) {
    if (scanf("%lf", &y) != 1) return 2;
    const casadi_real* arg[2] = {x, &y};
    casadi_real* res[2] = {xn, &u};
    if (controller_step(arg, res, iw, w, 0)) return 3;
    for (i = 0; i < CONTROLLER_ORDER; ++i) x[i] = xn[i];
    double ud = controller_sos_double(y, sd);
    float uf = controller_sos_float((float) y, sf);
    printf("%.17g %.17g %.9g\n", u, ud, (double) uf);
  }
  return 0;
}
"""


def test_casadi_step_function_is_the_state_space():
    K = paper_order16_tustin()
    f = step_function(K)
    rng = np.random.default_rng(2)
    x, y = rng.standard_normal(K.order), rng.standard_normal(1)
    xn, u = (np.asarray(v).ravel() for v in f(x, y))
    np.testing.assert_allclose(xn, K.A @ x + K.B @ y, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(u, K.C @ x + K.D @ y, rtol=1e-13, atol=1e-15)


@pytest.mark.skipif(CC is None, reason="no system C compiler (cc)")
def test_compiled_c_equals_python(tmp_path):
    K = paper_order16_tustin()
    sos = ss_to_sos(K)
    c_file, h_file = generate_c(K, sos, tmp_path, "controller", FS, 1)
    assert "controller_sos_float" in h_file.read_text()
    (tmp_path / "driver.c").write_text(DRIVER)
    exe = tmp_path / "driver"
    subprocess.run([CC, "-O2", "-std=c99", "-ffp-contract=off", "-o", str(exe),
                    str(tmp_path / "driver.c"), str(c_file), "-lm"], check=True, cwd=tmp_path,
                   capture_output=True)
    # test signal: a chirp through mode 1 .. 7 plus noise, 2000 samples (0.5 s), Pa
    n = 2000
    t = np.arange(n) / FS
    rng = np.random.default_rng(5)
    y = np.sin(2 * np.pi * (100 * t + 200 * t ** 2)) + 0.1 * rng.standard_normal(n)
    inp = f"{n}\n" + "\n".join("%.17g" % v for v in y) + "\n"
    out = subprocess.run([str(exe)], input=inp, capture_output=True, text=True, check=True)
    res = np.array([[float(v) for v in line.split()] for line in out.stdout.splitlines()])
    u_ss = simulate_ss(K, y)
    scale = np.abs(u_ss).max()
    # double: the CasADi step function and the double cascade equal the Python simulation
    assert np.abs(res[:, 0] - u_ss).max() <= 1e-9 * scale
    assert np.abs(res[:, 1] - u_ss).max() <= 1e-9 * scale
    # float: within 1e-4 (relative to the largest output) of the double simulation, and equal to
    # the Python float32 emulation of the same operations to float32 rounding
    assert np.abs(res[:, 2] - u_ss).max() <= 1e-4 * scale
    u32 = sos_filter(sos, y.astype(np.float32), np.float32).astype(float)
    assert np.abs(res[:, 2] - u32).max() <= 1e-6 * scale


def test_header_states_the_work_sizes_the_code_defines(tmp_path):
    import re

    K = paper_order16_tustin()
    _, h_file = generate_c(K, ss_to_sos(K), tmp_path, "controller", FS, 1)
    head = h_file.read_text()
    for name in ("controller_step_SZ_IW", "controller_step_SZ_W"):
        defined = re.search(rf"^#define {name} (\d+)", head, re.M).group(1)
        assert f"{name} ({defined})" in head, name          # the comment says what the code needs
