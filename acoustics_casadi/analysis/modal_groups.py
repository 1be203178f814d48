"""``E(t)`` of many loops at once: their modal blocks grouped by rate, one CVODES call per group.

Every job (a loop and the input that is pulsed) is put in its scaled real block-diagonal form
(:func:`acoustics_casadi.analysis.timeresponse.modal_form`): ``z = T^{-1} x``, decoupled ``1 x 1``
and ``2 x 2`` blocks ``z_b' = A_b z_b``, and ``y_e = sum_b M_b z_b`` with ``M = C_e T``. Block
``b`` of job ``j`` is integrated in the state ``w_b = z_b |M_b| / R_j``, where
``R_j = sum_b |M_b| |z_b(0)|`` bounds ``|y_e|`` of that job: a unit error in any state is then the
same share of any job's ``|y_e|``, so one absolute tolerance serves every job of a call.

Why groups
----------
The Adams steps of CVODES are set by the fastest block of a call (about 4 to 10 steps per
radian of its rate at the tolerances used, measured on the paper's loops), and a step costs
about ``5 + 0.03 n`` microseconds for ``n`` states. So:

* a block is integrated only up to its **horizon**: the time after which its bound
  ``|M_b| |z_b(0)| exp(-sigma_b t)`` stays below :data:`DROP` of ``R_j`` (it then changes ``E``
  by less than ``2 DROP`` of it; unstable blocks keep the whole horizon);
* the blocks of all jobs are sorted by **rate** ``|omega_b| + |sigma_b|`` (1/s) and cut into
  groups of neighbouring rates (:func:`plan`), each integrated by one ``casadi.integrator`` from
  0 to its latest horizon: slow blocks take long steps, fast ones stop early, and the per-step
  overhead is shared by the jobs of a group. The cut minimises the modelled work
  (:func:`group_cost`) by dynamic programming over rate bins.

The groups are independent, so they may be computed in any order or by two processes; the states
of each come back on their grid prefix and ``y_e`` of a job is the sum over the groups
(:func:`energies`): the same numbers whichever process computed which group.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from acoustics_casadi.analysis.cvodes import integrate, options

__all__ = ["DROP", "ModalJob", "Group", "prepare", "plan", "group_cost", "integrate_group",
           "energies", "tolerances"]

#: A block whose bound has fallen below ``DROP`` times its job's bound ``R_j`` is left out of the
#: rest of the horizon: it changes ``E`` by less than ``2 DROP`` of it, 1e-6 of ``E`` at its 60 dB
#: point.
DROP = 1e-10

#: The cost model of :func:`group_cost` (microseconds), measured with CVODES Adams-Newton at
#: reltol 1e-10 on the paper run's loops (``scripts/bench_time_responses.py``): steps per radian
#: of the fastest block's rate, the cost of a step (fixed and per state), of an output point,
#: and of building and calling an integrator.
STEPS_PER_RADIAN = 7.5
STEP_US, STATE_STEP_US, OUTPUT_US, GROUP_US = 4.8, 0.035, 0.5, 3000.0

#: Neighbouring rates within this factor share a bin (the unit :func:`plan` cuts along).
BIN_RATIO = 1.15


@dataclass(frozen=True)
class ModalJob:
    """One job in the scaled modal form (see the module docstring).

    Attributes
    ----------
    Ab : (n, n) ndarray
        Block-diagonal state matrix of the kept blocks, 1/s.
    w0 : (n,) ndarray
        Scaled initial state.
    out : (m, n) ndarray
        ``y_e = out @ w`` (the job's bound ``R_j`` folded in).
    blocks : list of ndarray
        Index arrays of the blocks into ``w``.
    rate : (nb,) ndarray
        ``|omega_b| + |sigma_b|`` of each block, 1/s.
    horizon : (nb,) ndarray
        Time up to which each block is integrated, s.
    """

    Ab: np.ndarray
    w0: np.ndarray
    out: np.ndarray
    blocks: list
    rate: np.ndarray
    horizon: np.ndarray


@dataclass(frozen=True)
class Group:
    """Blocks of several jobs integrated by one CVODES call on ``t[0..k]``.

    Attributes
    ----------
    members : list of (int, ndarray)
        ``(job index, state indices into that job's w)``.
    k : int
        Index of the last output time.
    rate : float
        The fastest rate of its blocks, 1/s.
    """

    members: list
    k: int
    rate: float

    @property
    def n_states(self) -> int:
        return sum(idx.size for _, idx in self.members)


def prepare(form, x0, Ce, t_end: float) -> ModalJob | None:
    """The :class:`ModalJob` of ``x' = A x``, ``x(0) = x0``, ``y_e = Ce x`` from its modal form.

    Parameters
    ----------
    form : (Ab, T, blocks)
        :func:`~acoustics_casadi.analysis.timeresponse.modal_form` of ``A`` (not ``None``).
    x0 : (n,) ndarray
    Ce : (m, n) ndarray
    t_end : float
        End of the horizon, s.

    Returns
    -------
    ModalJob or None
        ``None`` when no block reaches ``E`` (``E = 0`` for all times).
    """
    Ab, T, blocks = form
    z0 = np.linalg.solve(T, x0)
    M = Ce @ T
    cb = np.array([np.linalg.norm(M[:, b]) for b in blocks])
    zb = np.array([np.linalg.norm(z0[b]) for b in blocks])
    sigma = -np.array([Ab[b[0], b[0]] for b in blocks])
    reach = cb * zb
    R = float(reach.sum())
    keep = np.nonzero((reach > 1e-15 * R) | (sigma < 0))[0]
    if keep.size == 0 or R == 0:
        return None
    omega = np.array([abs(Ab[blocks[b][0], blocks[b][-1]]) for b in keep])
    floor = DROP * R
    with np.errstate(divide="ignore", invalid="ignore"):
        life = np.where(sigma[keep] > 0,
                        np.log(np.maximum(reach[keep], floor) / floor) / sigma[keep], np.inf)
    idx = np.concatenate([blocks[b] for b in keep])
    s = np.concatenate([np.full(blocks[b].size, (cb[b] if cb[b] > 0 else 1.0) / R) for b in keep])
    sizes = np.array([blocks[b].size for b in keep])
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    return ModalJob(Ab=Ab[np.ix_(idx, idx)], w0=z0[idx] * s, out=M[:, idx] / s,
                    blocks=[np.arange(a, a + n) for a, n in zip(starts, sizes)],
                    rate=omega + np.abs(sigma[keep]), horizon=np.minimum(life, t_end))


def group_cost(rate, horizon, n_states, k) -> float:
    """Modelled work of one group, microseconds: its steps (set by its fastest block and its
    latest horizon) times the cost of a step of ``n_states`` states, its ``k`` outputs, and the
    integrator's construction and call."""
    steps = STEPS_PER_RADIAN * rate * horizon
    return steps * (STEP_US + STATE_STEP_US * n_states) + OUTPUT_US * k + GROUP_US


def plan(jobs, t) -> list:
    """The groups of ``jobs`` (a list of :class:`ModalJob`) on the grid ``t``, cheapest first.

    The blocks of all jobs are sorted by rate and put in bins of rates within
    :data:`BIN_RATIO`; contiguous runs of bins form the groups that minimise the sum of
    :func:`group_cost` (dynamic programming over the bins). A block whose horizon ends before
    ``t[1]`` only contributes at ``t[0]`` and is in no group.
    """
    rows = [(j, b) for j, job in enumerate(jobs) for b in range(len(job.blocks))]
    if not rows:
        return []
    rate = np.array([jobs[j].rate[b] for j, b in rows])
    hor = np.array([jobs[j].horizon[b] for j, b in rows])
    size = np.array([jobs[j].blocks[b].size for j, b in rows])
    live = hor >= t[1]
    order = np.nonzero(live)[0][np.argsort(rate[live], kind="stable")]
    if order.size == 0:
        return []
    r = np.maximum(rate[order], 1e-12)
    edges = np.nonzero(np.diff(np.floor(np.log(r / r[0]) / np.log(BIN_RATIO))) > 0)[0] + 1
    bins = np.split(np.arange(order.size), edges)
    cuts = _cut(bins, rate[order], hor[order], size[order], t)
    groups = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        sel = order[np.concatenate(bins[a:b])]
        k = min(int(np.searchsorted(t, hor[sel].max())), t.size - 1)
        members = {}
        for i in sel:
            j, blk = rows[i]
            members.setdefault(j, []).append(jobs[j].blocks[blk])
        groups.append(Group([(j, np.concatenate(v)) for j, v in sorted(members.items())], k,
                            float(rate[sel].max())))
    return groups


def _cut(bins, rate, hor, size, t) -> list:
    """Bin indices ``0 = c_0 < c_1 < ... = len(bins)`` of the cheapest contiguous grouping."""
    nb = len(bins)
    top = np.array([rate[b].max() for b in bins])
    far = np.array([hor[b].max() for b in bins])
    n = np.array([size[b].sum() for b in bins])
    best, prev = np.full(nb + 1, np.inf), np.zeros(nb + 1, dtype=int)
    best[0] = 0.0
    for e in range(1, nb + 1):                   # group = bins s..e-1; rates increase with e
        s = np.arange(e)
        H = np.maximum.accumulate(far[:e][::-1])[::-1]           # latest horizon of bins s..e-1
        N = np.cumsum(n[:e][::-1])[::-1]
        k = np.minimum(np.searchsorted(t, H), t.size - 1)
        c = best[s] + group_cost(top[e - 1], H, N, k)
        prev[e] = int(np.argmin(c))
        best[e] = c[prev[e]]
    cuts, e = [nb], nb
    while e > 0:
        e = prev[e]
        cuts.append(e)
    return cuts[::-1]


def integrate_group(jobs, group: Group, t, opts) -> list:
    """The states of ``group``'s blocks on ``t[0..group.k]`` by one CVODES call; a list with one
    ``(n_j, k + 1)`` array per member, in the order of ``group.members``."""
    A = sp.block_diag([jobs[j].Ab[np.ix_(idx, idx)] for j, idx in group.members], format="csc")
    w0 = np.concatenate([jobs[j].w0[idx] for j, idx in group.members])
    W = integrate(A, w0, t[:group.k + 1], opts)
    sizes = np.cumsum([idx.size for _, idx in group.members])[:-1]
    return np.split(W, sizes, axis=0)


def energies(jobs, groups, states, t) -> list:
    """``E(t) = |y_e(t)|^2`` of every job: ``y_e`` summed over the groups (each on its prefix of
    ``t``), blocks in no group counted at ``t[0]`` only."""
    y = [np.zeros((job.out.shape[0], t.size)) for job in jobs]
    seen = [np.zeros(job.w0.size, dtype=bool) for job in jobs]
    for group, parts in zip(groups, states):
        for (j, idx), W in zip(group.members, parts):
            y[j][:, :group.k + 1] += jobs[j].out[:, idx] @ W
            seen[j][idx] = True
    for j, job in enumerate(jobs):
        rest = ~seen[j]
        y[j][:, 0] += job.out[:, rest] @ job.w0[rest]
    return [np.einsum("ij,ij->j", yj, yj) for yj in y]


def tolerances(method: str, reltol: float) -> dict:
    """CVODES options of a grouped call: the scaled states share one absolute tolerance,
    ``1e-4 reltol`` of each job's bound (``1e-14`` at the default ``reltol = 1e-10``).

    ``1e-13`` (the tolerance of one loop integrated alone) is not enough once the groups stop
    early: on the paper's open room over 1.5 s the largest error of ``E`` down to its 60 dB point
    is then 1.0e-6 of ``E``, at the limit of what the tests ask; ``1e-14`` takes it to 6e-9 for
    about 20 % more steps on the paper run's five loops (measured)."""
    return options(method, reltol, 1e-4 * reltol)
