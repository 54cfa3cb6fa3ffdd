"""Rigid bodies with Cardan angles (paper Sec. 5, refs. [50, 51]).

q_c = [r_c, theta_c]: centroid position in the inertial frame and Cardan angles of the
body frame, A = R_1(theta_1) R_2(theta_2) R_3(theta_3) for the axis sequence ``seq``
(default x-y-z). Body-frame angular velocity w' = K'(theta) theta_dot with
K' = A^T [e_1, R_1 e_2, R_1 R_2 e_3]. Equations of motion (Lagrange, exact):

    m r_dd - F = 0
    K'^T [ J' (K' theta_dd + K'_dot theta_dot) + w' x J' w' ] - K'^T tau' = 0

The 6 coordinates are global unknowns of the monolithic system, integrated by
generalized-alpha like the plates; the Newton rows' derivatives come from complex-step
differentiation, exact to round-off.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from .integrators import AlphaArrays, AlphaParameters

_AXES = {"x": 0, "y": 1, "z": 2}


def _entries(axes: list[int]) -> tuple[np.ndarray, ...]:
    """Where the rotations about ``axes`` and their derivatives are not zero: index arrays
    (rotation m, order o, row, column) and which of (1, c, -c, s, -s) each entry is (c, s:
    cosine and sine of the m-th angle). About axis a, with (i, j) the next two axes, the
    rotation is P + c Q + s K (P: projector on a, Q = I - P, K: [j, i] = 1, [i, j] = -1),
    its derivatives -s Q + c K and -c Q - s K."""
    one, c, mc, s, ms = range(5)
    table = {0: [((0, 0), one), ((1, 1), c), ((2, 2), c), ((2, 1), s), ((1, 2), ms)],
             1: [((1, 1), ms), ((2, 2), ms), ((2, 1), c), ((1, 2), mc)],
             2: [((1, 1), mc), ((2, 2), mc), ((2, 1), ms), ((1, 2), s)]}
    out = []
    for m, a in enumerate(axes):
        ax = (a, (a + 1) % 3, (a + 2) % 3)        # local (axis, i, j) -> global index
        out += [(m, o, ax[r], ax[k], which) for o, rows in table.items()
                for (r, k), which in rows]
    return tuple(np.array(col) for col in zip(*out))


# derivative orders (of the first, second, third rotation) of A, dA/dtheta_k, and
# d2A/dtheta_k dtheta_l (k, l row-major): one batched product for all of them
_ORDERS = np.array([[0, 0, 0]] + [[int(k == m) for m in range(3)] for k in range(3)]
                   + [[int(k == m) + int(l == m) for m in range(3)]
                      for k in range(3) for l in range(3)])


class CardanFrame:
    """A(theta), its first/second derivatives and K' for a Cardan sequence (complex-safe).

    Every method takes angles theta (..., 3) with any leading axes (a batch of poses, e.g.
    the complex-step directions of a Jacobian) and returns arrays with those axes first."""

    def __init__(self, seq: str = "xyz") -> None:
        if len(seq) != 3 or any(c not in _AXES for c in seq) or seq[0] == seq[1] or \
                seq[1] == seq[2] or seq[0] == seq[2]:
            raise ValueError(f"Cardan sequence must be three distinct axes like 'xyz', got {seq!r}")
        self.seq = seq
        self.axes = [_AXES[c] for c in seq]
        self._where = _entries(self.axes)

    def rotations(self, theta) -> np.ndarray:
        """R[..., m, o]: the o-th derivative (o = 0, 1, 2) of the m-th elementary rotation
        (..., 3, 3, 3, 3): P + c Q + s K, -s Q + c K, -c Q - s K."""
        theta = np.asarray(theta)
        c, s = np.cos(theta), np.sin(theta)
        values = np.empty(theta.shape + (5,), dtype=c.dtype)                # (..., 3, 5)
        values[..., 0], values[..., 1], values[..., 2] = 1.0, c, -c
        values[..., 3], values[..., 4] = s, -s
        m, o, i, j, which = self._where
        R = np.zeros(theta.shape[:-1] + (3, 3, 3, 3), dtype=values.dtype)
        R[..., m, o, i, j] = values[..., m, which]
        return R

    def _products(self, theta, n: int) -> np.ndarray:
        """The first n products of _ORDERS (..., n, 3, 3)."""
        R = self.rotations(theta)
        o = _ORDERS[:n]
        return R[..., 0, o[:, 0], :, :] @ R[..., 1, o[:, 1], :, :] @ R[..., 2, o[:, 2], :, :]

    def matrix(self, theta) -> np.ndarray:
        """A(theta) (..., 3, 3)."""
        R = self.rotations(theta)
        return R[..., 0, 0, :, :] @ R[..., 1, 0, :, :] @ R[..., 2, 0, :, :]

    def with_derivatives(self, theta, second: bool = False):
        """(A, dA, ddA): A (..., 3, 3), dA[..., k] = dA/dtheta_k (..., 3, 3, 3) and
        ddA[..., k, l] (..., 3, 3, 3, 3), None unless ``second``; one batch of products."""
        M = self._products(theta, 13 if second else 4)
        ddA = M[..., 4:, :, :].reshape(M.shape[:-3] + (3, 3, 3, 3)) if second else None
        return M[..., 0, :, :], M[..., 1:4, :, :], ddA

    def body_rate_matrix(self, theta):
        """K'(theta) (..., 3, 3) (w' = K' theta_dot) and dK'/dtheta_k (..., 3, 3, 3)."""
        R = self.rotations(theta)
        a1, a2, a3 = self.axes
        R2, R3 = R[..., 1, 0, :, :], R[..., 2, 0, :, :]
        dR2, dR3 = R[..., 1, 1, :, :], R[..., 2, 1, :, :]
        R2e1 = R2[..., a1, None, :]                     # (R_2^T e_1)^T, (..., 1, 3)
        Kp = np.zeros(R3.shape, dtype=R3.dtype)
        Kp[..., :, 0] = (R2e1 @ R3)[..., 0, :]          # R_3^T R_2^T e_1
        Kp[..., :, 1] = R3[..., a2, :]                  # R_3^T e_2
        Kp[..., a3, 2] = 1.0                            # e_3
        dK = np.zeros(R3.shape[:-2] + (3, 3, 3), dtype=R3.dtype)
        dK[..., 1, :, 0] = (dR2[..., a1, None, :] @ R3)[..., 0, :]
        dK[..., 2, :, 0] = (R2e1 @ dR3)[..., 0, :]
        dK[..., 2, :, 1] = dR3[..., a2, :]
        return Kp, dK


class RigidBody:
    """A rigid body: mass, body-frame inertia J', initial pose, applied force/torque.

    ``force(t)`` and ``torque(t)`` (inertial frame) are optional callables. Coordinates
    can be prescribed with :meth:`prescribe` (e.g. the satellite's fixed translation and
    driven rotation of Sec. 7.1.3), up to a release time after which they are free.
    """

    def __init__(self, name: str, mass: float, inertia: Sequence[Sequence[float]] | Sequence[float],
                 position: Sequence[float] = (0.0, 0.0, 0.0),
                 angles: Sequence[float] = (0.0, 0.0, 0.0), seq: str = "xyz",
                 force: Callable[[float], np.ndarray] | None = None,
                 torque: Callable[[float], np.ndarray] | None = None,
                 gravity: Sequence[float] | None = None) -> None:
        if not mass > 0:
            raise ValueError(f"rigid body {name!r}: mass must be positive, got {mass!r}")
        J = np.asarray(inertia, dtype=float)
        J = np.diag(J) if J.shape == (3,) else J
        if J.shape != (3, 3) or not np.allclose(J, J.T) or np.linalg.eigvalsh(J).min() <= 0:
            raise ValueError(f"rigid body {name!r}: inertia must be symmetric positive definite")
        self.name = name
        self.mass = float(mass)
        self.J = J
        self.frame = CardanFrame(seq)
        self.q = np.concatenate([np.asarray(position, float), np.asarray(angles, float)])
        self.q0 = self.q.copy()
        self.force = force
        self.torque = torque
        self.gravity = None if gravity is None else np.asarray(gravity, float)
        self.prescribed: dict[int, Callable[[float], float]] = {}   # held at the step's time
        self._prescriptions: dict[int, tuple[Callable[[float], float], float | None]] = {}
        self.alpha: AlphaArrays | None = None
        self.t = 0.0

    # -- set-up -------------------------------------------------------------------------
    def prescribe(self, index: int, value: Callable[[float], float],
                  until: float | None = None) -> None:
        """Hold coordinate ``index`` (0-2: r_c, 3-5: Cardan angles) at value(t); with
        ``until``, only in the steps that end by then: a step ending later is solved with the
        coordinate free, from the state the prescription left (its released motion)."""
        if index not in range(6):
            raise ValueError(f"rigid body {self.name!r}: coordinate index must be 0..5, got {index!r}")
        self._prescriptions[index] = (value, None if until is None else float(until))
        self.prescribed[index] = value

    def integrate(self, params: AlphaParameters) -> AlphaArrays:
        """Generalized-alpha state on the body's coordinates (starting at rest)."""
        self.alpha = AlphaArrays(self.q, params)
        return self.alpha

    def set_time(self, t: float) -> None:
        """Time of the step being solved: the coordinates held in it (not released before
        t, a step ending at the release time still held) set to their values."""
        self.t = t
        self.prescribed = {k: f for k, (f, until) in self._prescriptions.items()
                           if until is None or t - until <= 1e-9 * max(1.0, abs(until))}
        for k, f in self.prescribed.items():
            self.q[k] = f(t)

    # -- kinematics ---------------------------------------------------------------------
    def rotation(self, q=None) -> np.ndarray:
        q = self.q if q is None else q
        return self.frame.matrix(q[3:])

    def body_angular_velocity(self, q, qd):
        Kp, _ = self.frame.body_rate_matrix(q[3:])
        return Kp @ qd[3:]

    # -- equations of motion ------------------------------------------------------------
    def residual_of(self, q: np.ndarray) -> np.ndarray:
        """6 residual rows at t_{n+1} for coordinates q (..., 6) (complex-safe; leading axes:
        a batch of coordinate sets)."""
        a = self.alpha
        if a is None:  # statics: no inertia
            qdd = qd = np.zeros_like(q)
        else:
            qdd, qd = a.acceleration_of(q), a.velocity_of(q)
        th, thd, thdd = q[..., 3:], qd[..., 3:], qdd[..., 3:]
        Kp, dK = self.frame.body_rate_matrix(th)
        Kdot = (thd[..., None, :] @ dK.reshape(dK.shape[:-3] + (3, 9)))[..., 0, :] \
            .reshape(Kp.shape)                                         # sum_k dK_k thd_k
        w = (Kp @ thd[..., None])[..., 0]
        wdot = (Kp @ thdd[..., None] + Kdot @ thd[..., None])[..., 0]
        Jw = w @ self.J       # J' symmetric
        F = np.zeros(3) if self.force is None else np.asarray(self.force(self.t), float)
        if self.gravity is not None:
            F = F + self.mass * self.gravity
        tau = wdot @ self.J + np.stack([w[..., 1] * Jw[..., 2] - w[..., 2] * Jw[..., 1],
                                        w[..., 2] * Jw[..., 0] - w[..., 0] * Jw[..., 2],
                                        w[..., 0] * Jw[..., 1] - w[..., 1] * Jw[..., 0]], -1)
        if self.torque is not None:   # the applied torque in the body frame, A^T tau
            tau = tau - np.asarray(self.torque(self.t), float) @ self.frame.matrix(th)
        r_rows = self.mass * qdd[..., :3] - F
        th_rows = (tau[..., None, :] @ Kp)[..., 0, :]                  # K'^T tau
        return np.concatenate([r_rows, th_rows], axis=-1)

    def residual(self) -> np.ndarray:
        return self.residual_of(self.q).real

    def free(self) -> np.ndarray:
        """Indices of the coordinates that are not prescribed."""
        return np.array([k for k in range(6) if k not in self.prescribed], dtype=np.int64)

    def jacobian(self, columns: Sequence[int] | None = None) -> np.ndarray:
        """d(residual)/dq[columns] (default all 6) by complex-step differentiation (exact
        to round-off), all columns in one batched evaluation: (6, len(columns))."""
        h = 1e-30
        cols = np.arange(6) if columns is None else np.asarray(columns, dtype=np.int64)
        qc = np.repeat(self.q[None].astype(complex), len(cols), axis=0)
        qc[np.arange(len(cols)), cols] += 1j * h
        return self.residual_of(qc).imag.T / h

    # -- diagnostics --------------------------------------------------------------------
    def velocity(self) -> np.ndarray:
        """q_dot at the last accepted step."""
        return self.alpha.v.copy() if self.alpha is not None else np.zeros(6)

    def kinetic_energy(self) -> float:
        qd = self.velocity()
        w = self.body_angular_velocity(self.q, qd)
        return 0.5 * self.mass * qd[:3] @ qd[:3] + 0.5 * w @ self.J @ w

    def linear_momentum(self) -> np.ndarray:
        return self.mass * self.velocity()[:3]

    def angular_momentum(self) -> np.ndarray:
        """About the inertial origin: r x m v + A J' w'."""
        qd = self.velocity()
        w = self.body_angular_velocity(self.q, qd)
        return np.cross(self.q[:3], self.mass * qd[:3]) + self.rotation() @ (self.J @ w)

    def angular_velocity(self) -> np.ndarray:
        """Body-frame angular velocity w' at the last accepted step."""
        return self.body_angular_velocity(self.q, self.velocity())
