"""Generalized-alpha on a varying step sequence (rftc_fem/integrators.py, docs/stability.md).

References: the scheme is second order (Arnold & Bruels [53]) for any step sequence once the
algorithmic acceleration a_n is moved to the offset of the new step; at rho_inf = 1 it is the
trapezoidal rule, whose discrete energy of a linear system is conserved for any step sizes
(the identity E_{n+1} - E_n = h/4 (v_{n+1} + v_n)^T [M (a_n + a_{n+1}) + K (q_n + q_{n+1})] = 0).
"""
import numpy as np
import pytest

from rftc_fem.integrators import AlphaArrays, AlphaParameters

PATTERN = (1.0, 2.0, 4.0, 1.5, 3.0)   # relative step sizes, cycled
T_END = 0.77                          # not a multiple of the period (no error cancellation)


def oscillator(rho_inf: float, K: np.ndarray, q0: np.ndarray, steps: list[float]):
    """M = I, qdd + K q = 0 from rest at q0; each step's linear system solved exactly."""
    q = q0.astype(float).copy()
    al = AlphaArrays(q, AlphaParameters(rho_inf))
    al.set_initial(np.zeros_like(q), -K @ q)
    energies = [0.5 * q @ K @ q]
    for h in steps:
        al.prepare(h)
        # beta' (q - q_hat) + acc_hat + K q = 0
        q[:] = np.linalg.solve(al.beta_p * np.eye(len(q)) + K, al.beta_p * al.q_hat - al.acc_hat)
        al.update()
        energies.append(0.5 * al.v @ al.v + 0.5 * q @ K @ q)
    return q, al.v, np.array(energies)


def cycled_steps(n: int) -> list[float]:
    """Steps of the cycled pattern, n of them on average, ending exactly at T_END."""
    base = T_END / (n * np.mean(PATTERN))
    steps, t, k = [], 0.0, 0
    while T_END - t > 1e-12:
        steps.append(min(base * PATTERN[k % len(PATTERN)], T_END - t))
        t += steps[-1]
        k += 1
    return steps


@pytest.mark.parametrize("rho_inf", [0.0, 0.5, 0.8])
def test_second_order_on_varying_steps(rho_inf):
    """x'' + w^2 x = 0 (w = 2 pi): the error at T_END falls by >= 2^1.8 per halving of all
    steps (order 2; with the a_n history kept at the old offset it is order 1)."""
    w2 = np.array([[(2.0 * np.pi) ** 2]])
    errors = []
    for n in (100, 200, 400):
        q, _, _ = oscillator(rho_inf, w2, np.array([1.0]), cycled_steps(n))
        errors.append(abs(q[0] - np.cos(2.0 * np.pi * T_END)))
    orders = np.log2(np.array(errors[:-1]) / errors[1:])
    assert orders.min() > 1.8, (errors, orders)


def test_trapezoidal_energy_on_varying_steps():
    """rho_inf = 1 on a stiff two-mode system (omega = 1 and 1e3) with steps from 0.01 to
    5 (omega h up to 5e3), halved and doubled at random: energy conserved to round-off."""
    rng = np.random.default_rng(7)
    R = np.linalg.qr(rng.normal(size=(2, 2)))[0]
    K = R @ np.diag([1.0, 1e6]) @ R.T
    steps = list(10.0 ** rng.uniform(-2.0, np.log10(5.0), size=200))
    _, _, e = oscillator(1.0, K, np.array([1.0, 0.3]), steps)
    assert np.abs(e / e[0] - 1.0).max() < 1e-11


def test_cantilever_at_two_periods(verification):
    """The verification strip (tip-load release, w/L = 1e-3) at dt = 2 T, rho_inf = 1:
    Newton converges from q_n + h qd_n without a rejected step, and the energy stays at E0
    within the 1e-5 the strip's geometric nonlinearity leaves (docs/stability.md, dt cases)."""
    period = 1.0 / (1.8751040687**2 / (2.0 * np.pi) * np.sqrt(1e9 * 0.01**2 / 12.0 / 100.0))
    r = verification.cantilever_vibration(nx=8, dt=2.0 * period, periods=6.0, rho_inf=1.0)
    assert r["status"] == "completed"
    assert r["rejected_steps"] == 0
    assert abs(r["result"]["energy_drift"]) < 1e-5
    assert r["result"]["energy_max_increase"] < 1e-5
