"""Independent planar references for the spin-up benchmark (tests/test_spin_up.py).

Written from scratch here, sharing nothing with rftc_fem: a planar beam in the inertial frame
discretized by cubic Hermite elements in absolute nodal coordinates (nodal position r and
slope r_x in the plane), with the geometrically exact strain energy

    U = int EA/2 eps^2 + EI/2 kappa^2 dx,  eps = (r'.r' - 1)/2,
    kappa = (r' x r'') / |r'|^3,

integrated in time by SciPy's Radau IIA (variable step, error controlled). The root is held
kinematically: r(0) = 0 and r_x(0) = (cos theta, sin theta) -- the standard ANCF clamp of
a slope to the hub frame -- with theta(t) prescribed, and the root coordinates are eliminated
(their accelerations enter as a known load). Also the linear floating-frame model of the same
beam: transverse displacement v in the rotating frame, Euler-Bernoulli bending, the
centrifugal softening -omega^2 M v kept and the centrifugal (geometric) stiffening missing:
M v'' + (K - omega^2 M) v = -omega_dot f, f_i = int rhoA x N_i dx.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

_XG, _WG = np.polynomial.legendre.leggauss(6)
_XI, _W = 0.5 * (_XG + 1.0), 0.5 * _WG


def _hermite(le: float):
    """Cubic Hermite shape functions on [0, le] at the Gauss points: N, N', N'' (ng, 4)."""
    x = _XI
    N = np.stack([1 - 3 * x**2 + 2 * x**3, le * (x - 2 * x**2 + x**3), 3 * x**2 - 2 * x**3,
                  le * (-x**2 + x**3)], axis=1)
    dN = np.stack([-6 * x + 6 * x**2, le * (1 - 4 * x + 3 * x**2), 6 * x - 6 * x**2,
                   le * (-2 * x + 3 * x**2)], axis=1) / le
    ddN = np.stack([-6 + 12 * x, le * (-4 + 6 * x), 6 - 12 * x, le * (-2 + 6 * x)],
                   axis=1) / le**2
    return N, dN, ddN


class PlanarBeam:
    """Absolute-coordinate planar beam of n elements; DOFs per node [r_a, r_b, rx_a, rx_b]."""

    def __init__(self, length: float, EA: float, EI: float, rhoA: float, n: int) -> None:
        self.L, self.EA, self.EI, self.n = length, EA, EI, n
        self.le = length / n
        self.N, self.dN, self.ddN = _hermite(self.le)
        self.ndof = 4 * (n + 1)
        # element DOF slots: node k of element e -> 4 (e + k // 2) + 2 (k % 2) + component
        self.slots = np.array([[4 * (e + k // 2) + 2 * (k % 2) for k in range(4)]
                               for e in range(n)])
        Me = rhoA * self.le * np.einsum("g,gi,gj->ij", _W, self.N, self.N)
        self.M = np.zeros((self.ndof, self.ndof))
        for e in range(n):
            for i in range(4):
                for j in range(4):
                    for c in range(2):
                        self.M[self.slots[e, i] + c, self.slots[e, j] + c] += Me[i, j]

    def gather(self, q: np.ndarray) -> np.ndarray:
        """(n, 4, 2) element nodal vectors."""
        return q[self.slots[:, :, None] + np.arange(2)]

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """dU/dq (complex-safe, for the complex-step Hessian)."""
        qe = self.gather(q)
        r1 = np.einsum("gk,ekc->egc", self.dN, qe)
        r2 = np.einsum("gk,ekc->egc", self.ddN, qe)
        g = r1[..., 0] ** 2 + r1[..., 1] ** 2
        eps = 0.5 * (g - 1.0)
        c = r1[..., 0] * r2[..., 1] - r1[..., 1] * r2[..., 0]
        kap = c * g ** -1.5
        # d/dqe[k, :] of eps, c, g
        deps = np.einsum("gk,egc->egkc", self.dN, r1)
        dc = (np.einsum("gk,egc->egkc", self.dN, np.stack([r2[..., 1], -r2[..., 0]], -1))
              + np.einsum("gk,egc->egkc", self.ddN, np.stack([-r1[..., 1], r1[..., 0]], -1)))
        dkap = g[..., None, None] ** -1.5 * dc - 3.0 * (c * g ** -2.5)[..., None, None] * deps
        fe = self.le * np.einsum("g,egkc->ekc", _W, self.EA * eps[..., None, None] * deps
                                 + self.EI * kap[..., None, None] * dkap)
        G = np.zeros(self.ndof, dtype=q.dtype)
        np.add.at(G, (self.slots[:, :, None] + np.arange(2)).ravel(), fe.ravel())
        return G

    def hessian(self, q: np.ndarray) -> np.ndarray:
        """d2U/dq2 by complex-step differentiation of the gradient (exact to round-off)."""
        h = 1e-30
        K = np.empty((self.ndof, self.ndof))
        for j in range(self.ndof):
            dq = q.astype(complex)
            dq[j] += 1j * h
            K[:, j] = self.gradient(dq).imag / h
        return K

    def straight(self) -> np.ndarray:
        """Reference configuration along +a."""
        q = np.zeros(self.ndof)
        q[0::4] = np.linspace(0.0, self.L, self.n + 1)
        q[2::4] = 1.0
        return q


def spin_up(beam: PlanarBeam, theta: Callable, omega: Callable, omega_dot: Callable,
            times: np.ndarray, rtol: float = 1e-6, atol_q: float = 1e-7,
            atol_v: float = 1e-3) -> dict:
    """Root clamped to a hub turning by theta(t) about the out-of-plane axis. Returns the tip's
    transverse v and axial u displacement in the rotating frame at ``times``.

    The axial modes (up to ~1e4 rad/s) are barely excited; the loose velocity tolerance
    ``atol_v`` keeps Radau from resolving their micro-oscillation."""
    free = np.arange(4, beam.ndof)
    root = np.arange(4)
    Mff = beam.M[np.ix_(free, free)]
    Mfp = beam.M[np.ix_(free, root)]
    Minv = np.linalg.inv(Mff)
    nf = len(free)

    def root_state(t):
        th, w, wd = theta(t), omega(t), omega_dot(t)
        c, s = np.cos(th), np.sin(th)
        q = np.array([0.0, 0.0, c, s])
        a = np.array([0.0, 0.0, -s * wd - c * w * w, c * wd - s * w * w])
        return q, a

    def full(t, qf):
        q = np.empty(beam.ndof)
        q[root], q[free] = root_state(t)[0], qf
        return q

    def rhs(t, y):
        q = full(t, y[:nf])
        a_p = root_state(t)[1]
        acc = Minv @ (-beam.gradient(q)[free] - Mfp @ a_p)
        return np.concatenate([y[nf:], acc])

    def jac(t, y):
        K = beam.hessian(full(t, y[:nf]))[np.ix_(free, free)]
        J = np.zeros((2 * nf, 2 * nf))
        J[:nf, nf:] = np.eye(nf)
        J[nf:, :nf] = -Minv @ K
        return J

    y0 = np.concatenate([beam.straight()[free], np.zeros(nf)])
    sol = solve_ivp(rhs, (times[0], times[-1]), y0, method="Radau", t_eval=times, jac=jac,
                    rtol=rtol, atol=np.r_[np.full(nf, atol_q), np.full(nf, atol_v)])
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    tip = sol.y[nf - 4:nf - 2]  # tip node position (the last node's r)
    th = np.array([theta(t) for t in sol.t])
    v = -np.sin(th) * tip[0] + np.cos(th) * tip[1]
    u = np.cos(th) * tip[0] + np.sin(th) * tip[1] - beam.L
    return {"t": sol.t, "v": v, "u": u, "rhs_evaluations": sol.nfev}


def linear_floating_frame(length: float, EI: float, rhoA: float, n: int, omega: Callable,
                          omega_dot: Callable, times: np.ndarray) -> dict:
    """Linear floating-frame beam (no geometric stiffening): tip v at ``times``."""
    le = length / n
    N, _, ddN = _hermite(le)
    nd = 2 * (n + 1)
    M, K, f = np.zeros((nd, nd)), np.zeros((nd, nd)), np.zeros(nd)
    for e in range(n):
        idx = 2 * e + np.arange(4)
        x = e * le + le * _XI
        M[np.ix_(idx, idx)] += rhoA * le * np.einsum("g,gi,gj->ij", _W, N, N)
        K[np.ix_(idx, idx)] += EI * le * np.einsum("g,gi,gj->ij", _W, ddN, ddN)
        f[idx] += rhoA * le * np.einsum("g,g,gi->i", _W, x, N)
    fr = np.arange(2, nd)
    M, K, f = M[np.ix_(fr, fr)], K[np.ix_(fr, fr)], f[fr]
    Minv = np.linalg.inv(M)
    m = len(fr)

    def rhs(t, y):
        w = omega(t)
        return np.concatenate([y[m:], Minv @ (-(K - w * w * M) @ y[:m] - omega_dot(t) * f)])

    sol = solve_ivp(rhs, (times[0], times[-1]), np.zeros(2 * m), method="Radau",
                    t_eval=times, rtol=1e-8, atol=1e-10)
    return {"t": sol.t, "v": sol.y[m - 2], "success": sol.success}
