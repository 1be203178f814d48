"""E(t) of several loops at once (analysis.modal_groups, timeresponse.impulse_energies): the
grouped integration against the exact matrix exponential, its plan, and its two-process split."""

import numpy as np
import pytest

from acoustics_casadi.analysis import modal_groups as mg
from acoustics_casadi.analysis import timeresponse as tr
from acoustics_casadi.analysis.loops import close_loop, open_loop
from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.plant.modal import modal_plant
from paper_case import paper_truth


@pytest.fixture(scope="module")
def loops():
    """The paper's 51-mode truth model open and closed by two small controllers (stable)."""
    import control
    truth = modal_plant(paper_truth(), "primary", "control", "mic")
    K1 = control.ss([[-900.0, 300.0], [-300.0, -900.0]], [[1.0], [0.0]], [[-2e-5, 1e-5]], [[-1e-6]])
    K2 = control.ss([[-40.0, 700.0], [-700.0, -40.0]], [[1.0], [0.0]], [[-1e-5, 0.0]], [[0.0]])
    out = [open_loop(truth), close_loop(truth, K1), close_loop(truth, K2)]
    assert all(loop.summary().stable for loop in out)
    return out


def _jobs(loops, t):
    return [mg.prepare(tr.modal_form(loop.A), loop.B[:, 0], loop.Ce, t[-1]) for loop in loops]


def test_loops_together_equal_the_matrix_exponential(loops):
    """Issue 4's accuracy (1e-6 of the peak, and of E itself down to its 60 dB point) holds for
    every loop when all are integrated together in groups."""
    rs = tr.impulse_energies([(loop, 0) for loop in loops], 1.5, 3000)
    for loop, r in zip(loops, rs):
        ref = tr.energy_matrix_exponential(loop, r.t)
        assert np.max(np.abs(r.energy - ref)) <= 1e-6 * ref.max()
        big = ref >= 1e-6 * ref.max()
        assert np.max(np.abs(r.energy[big] - ref[big]) / ref[big]) <= 1e-6
        assert r.decay_time_60db_s == pytest.approx(tr.decay_time(r.t, ref), rel=1e-6)


def test_two_processes_give_the_same_numbers(loops):
    """The groups are independent: split over two processes (forked child) the energies are
    bit for bit those of one process (the same calls, summed in the same order)."""
    jobs = [(loop, 0) for loop in loops]
    t = np.linspace(0.0, 0.5, 500)
    assert len(mg.plan(_jobs(loops, t), t)) > 1                  # so there are two halves
    one = tr.impulse_energies(jobs, 0.5, 500, processes=1)
    two = tr.impulse_energies(jobs, 0.5, 500, processes=2)
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a.energy, b.energy)


def test_plan_covers_every_horizon_and_is_no_worse_than_one_group(loops):
    """Every block whose horizon reaches t[1] is in exactly one group, which is integrated up to
    the first grid time at or after its latest horizon; the dynamic programme's plan costs no
    more than integrating all blocks in one call (one of the plans it compares)."""
    t = np.linspace(0.0, 7.0, 7000)
    jobs = _jobs(loops, t)
    groups = mg.plan(jobs, t)
    times = [np.zeros(len(j.blocks), dtype=int) for j in jobs]
    for g in groups:
        latest = 0.0
        for j, idx in g.members:
            first = {int(b[0]): i for i, b in enumerate(jobs[j].blocks)}
            mine = [first[int(i)] for i in idx if int(i) in first]
            assert sum(jobs[j].blocks[b].size for b in mine) == idx.size     # whole blocks
            times[j][mine] += 1
            latest = max(latest, jobs[j].horizon[mine].max())
        assert g.k == min(int(np.searchsorted(t, latest)), t.size - 1)
        assert t[g.k] >= latest - 1e-12 and (g.k == 0 or t[g.k - 1] < latest)
    for j, c in zip(jobs, times):
        np.testing.assert_array_equal(c, (j.horizon >= t[1]).astype(int))
    cost = sum(mg.group_cost(g.rate, t[g.k], g.n_states, g.k) for g in groups)
    n = sum(j.w0.size for j in jobs)
    rate = max(j.rate.max() for j in jobs)
    assert cost <= mg.group_cost(rate, t[-1], n, t.size - 1) * (1 + 1e-12)
    assert len(groups) > 1


def test_dropped_blocks_change_e_by_less_than_the_bound(loops):
    """A block left out after its horizon has a bound below DROP of its job's bound R: E differs
    from the exact E by at most 2 s sqrt(E) + s^2 (s the sum of the bounds of the blocks left out
    at that time) plus the integration's error (1e-6 of E, 1e-9 of the peak), at every time."""
    loop = loops[0]
    t = np.linspace(0.0, 3.0, 1500)
    ref = tr.energy_matrix_exponential(loop, t)
    E = tr.impulse_energies([(loop, 0)], 3.0, 1500)[0].energy
    Ab, T, blocks = tr.modal_form(loop.A)
    z0 = np.linalg.solve(T, loop.B[:, 0])
    M = loop.Ce @ T
    reach = np.array([np.linalg.norm(M[:, b]) * np.linalg.norm(z0[b]) for b in blocks])
    sigma = -np.array([Ab[b[0], b[0]] for b in blocks])
    bound = reach[:, None] * np.exp(-sigma[:, None] * t[None, :])
    dropped = bound <= mg.DROP * reach.sum() * (1 + 1e-9)        # left out at these times
    s = np.where(dropped, bound, 0.0).sum(axis=0)
    tol = 2 * s * np.sqrt(ref) + s ** 2 + 1e-6 * ref + 1e-9 * ref.max()   # + the integration's
    assert np.all(np.abs(E - ref) <= tol)
    assert dropped[:, -1].sum() > len(blocks) // 2          # most blocks were left out by then


def test_an_ill_conditioned_loop_among_others_falls_back_on_its_own():
    """A loop whose eigenvectors are ill-conditioned (a Jordan block: no modal form) is
    integrated in its own coordinates; the others beside it are unchanged."""
    from acoustics_casadi.analysis.loops import ClosedLoop
    room = rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
                                 {"p": {"point": [0.0, 0.0]}}, {"mic": [1.34, 1.11]})
    ol = open_loop(modal_plant(room, "p"))
    A = np.array([[-5.0, 1.0], [0.0, -5.0]])
    jordan = ClosedLoop(A=A, B=np.array([[0.0], [1.0]]), C=np.eye(2), D=np.zeros((2, 1)),
                        n_plant=2, input_names=("w",), output_names=("e0", "e1"),
                        energy_rows=slice(0, 2))
    alone = tr.impulse_energies([(ol, 0)], 0.5, 200)[0]
    both = tr.impulse_energies([(jordan, 0), (ol, 0)], 0.5, 200)
    np.testing.assert_array_equal(both[1].energy, alone.energy)
    ref = tr.energy_matrix_exponential(jordan, both[0].t)
    np.testing.assert_allclose(both[0].energy, ref, rtol=1e-6, atol=1e-12 * ref.max())
