"""The adaptive step's local error estimates (rftc_fem/integrators.py, rftc_fem/simulation.py).

References: the theta-method's truncation error on p' = -lam p, exact from the closed-form
flow p_n exp(-lam h) of each step; the BFS shape functions' largest values, tabulated by
Basix; the T1 response of the Sec. 6.1 plate to a flux switched on at t = 0,
T1 = q / (2 k) (1 - exp(-t / tau)) (scripts/clamped_plate_thermal.py).
"""
import numpy as np
import pytest
from mpi4py import MPI
from dolfinx import fem

from rftc_fem import compat
from rftc_fem.elements import dof_weights
from rftc_fem.integrators import ThetaMethod, Tolerance
from rftc_fem.plate import rectangle
from rftc_fem.script_runs import run_script
from rftc_fem.tables import SEC6_PLATE, SEC62_FLUX

LAM = 2.0


def step(h0: float, k: int, vary: float) -> float:
    """Step k of a sequence that varies smoothly by up to ``vary`` h0 (0.3 vary a step)."""
    return h0 * (1.0 + vary * np.sin(0.3 * k))


def decay(theta: float, h0: float, vary: float, p0: np.ndarray, steps: int):
    """theta-method on p' = -LAM p (each DOF its own initial value) on ``step``; yields
    (estimate, true local error) of every step after the second."""
    msh = rectangle(MPI.COMM_SELF, 1.0, 1.0, 1, 1)
    p = fem.Function(compat.function_space(msh, compat.lagrange_element(msh, 1)))
    p.x.array[:] = p0
    it = ThetaMethod(p, theta)
    tol = Tolerance(1.0, temperature=1.0)           # weights 1: the raw estimate
    for k in range(steps):
        h = step(h0, k, vary)
        it.prepare(h)
        pn = it.p_n.x.array.copy()
        p.x.array[:] = pn * (1.0 - (1.0 - theta) * LAM * h) / (1.0 + theta * LAM * h)
        true = np.abs(pn * np.exp(-LAM * h) - p.x.array).max()
        est = it.local_error(tol)
        it.update()
        if k >= 2:
            yield est, true


def deviation(theta: float, h0: float, vary: float) -> float:
    """Largest |estimate / true local error - 1| over 60 steps."""
    pairs = decay(theta, h0, vary, np.array([1.0, 2.0, -3.0, 0.5]), 60)
    return max(abs(e / t - 1.0) for e, t in pairs)


@pytest.mark.parametrize("theta", [0.5, 1.0, 0.25])
def test_theta_estimate_is_the_truncation_error(theta):
    """On equal steps the estimate / true local error tends to 1 at first order in lam h
    (the divided differences are centred one step back): the deviation halves with h and
    is below 5 % at lam h = 0.005. On steps that change by up to 15 % from one to the next
    (the controller's steps change less) it stays within 20 %: the states then carry local
    errors that differ from step to step, and their differences enter the estimate."""
    coarse, fine = deviation(theta, 0.01, 0.0), deviation(theta, 0.0025, 0.0)
    assert fine < 0.05 and fine < coarse / 3.0, (coarse, fine)
    assert deviation(theta, 0.0025, 0.5) < 0.2


def test_trapezoid_ringing_of_a_stiff_mode_is_seen():
    """lam h = 100 with the trapezoid: p_n alternates in sign at almost undamped amplitude,
    a local error of the size of p itself; the estimate sees at least half of it."""
    pairs = list(decay(0.5, 100.0 / LAM, 0.0, np.array([1.0, 1.0, 1.0, 1.0]), 8))
    assert all(e > 0.5 * t for e, t in pairs), pairs
    assert all(t > 0.8 for _, t in pairs[:3])   # (49/51)^k of the start


def test_bfs_weights_are_the_shape_functions_largest_values():
    """dof_weights of the plate space: per DOF the max |phi| of its Basix basis function on
    the reference cell (1, 4/27, (4/27)^2), the same for every component of the block."""
    msh = rectangle(MPI.COMM_SELF, 2.0, 0.5, 1, 1)
    V = compat.function_space(msh, compat.bfs_element((3,)))
    w = dof_weights(V)
    s = np.linspace(0.0, 1.0, 61)
    pts = np.array([[a, b] for a in s for b in s])
    phi = compat._bfs_basix_element().tabulate(0, pts)[0, :, :, 0]   # (points, 16)
    cell = compat.cell_dofs_array(V)[0]
    for i, block in enumerate(cell):
        assert w[3 * block: 3 * block + 3] == pytest.approx([np.abs(phi[:, i]).max()] * 3,
                                                             rel=1e-12)
    assert sorted(set(np.round(w, 12))) == pytest.approx([(4 / 27) ** 2, 4 / 27, 1.0])


def _t1_error(tmp_path, name: str, extra: list[str]) -> tuple[float, dict]:
    """Largest |T1 - T1_ref(t)| h/2 (K, the face difference) of a linear-plate Sec. 6.1 run
    to 1 s (five tau) at --dt 0.2, and its summary."""
    q = SEC62_FLUX["constant"]["q_t"]
    args = ["--model", "linear", "--q-t", q, "--incidence", 0, "--nx", 4, "--ny", 2,
            "--t-end", 1.0, "--dt", 0.2, *extra]
    r = run_script("clamped_plate_thermal.py", args, tmp_path / name)
    d = SEC6_PLATE
    h, rho, c, k = d["thickness"], d["rho"], d["specific_heat"], d["conductivity"]
    tau = rho * c * h * h / (12.0 * k)
    t = r.probes["t"]
    ref = q / (2.0 * k) * (1.0 - np.exp(-t / tau))
    return float(np.abs(r.probes["P.T1"] - ref).max() * h / 2), r.summary


@pytest.mark.slow
def test_temperature_tolerance_resolves_a_flux_switched_on(tmp_path):
    """T1 rises with tau = 0.18 s after the flux switches on to a face difference of
    1.8 K; the trapezoid at a fixed 0.2 s rings (error 0.07 K). With --tol-temperature the
    step follows T1 (it starts at dt / 64): the error is 20x smaller at 1e-3 K, falls with the
    tolerance by > 3x per decade (order 2/3 of a decade is 4.6x) and stays within 20
    tolerances; the loose position tolerance does not bind (linear plate)."""
    fixed, _ = _t1_error(tmp_path, "fixed", [])
    errs, steps = [], []
    for tol in (1e-3, 1e-4):
        e, s = _t1_error(tmp_path, f"tol{tol:g}", ["--tol", 1.0, "--tol-temperature", tol])
        assert s["status"] == "completed" and s["tol_temperature"] == tol
        errs.append(e / tol)
        steps.append(s["steps"])
    assert fixed > 20 * errs[0] * 1e-3, (fixed, errs)
    assert errs[1] * 1e-4 < errs[0] * 1e-3 / 3.0 and max(errs) < 20.0, errs
    assert steps[1] > steps[0] > 5
