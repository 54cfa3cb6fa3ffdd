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


def _axis_matrices(axis: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, Q, K) of a coordinate axis: projector on it, on its normal plane, cross matrix."""
    P = np.zeros((3, 3))
    P[axis, axis] = 1.0
    K = np.zeros((3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    K[j, i], K[i, j] = 1.0, -1.0
    return P, np.eye(3) - P, K


_AXIS_MATRICES = [_axis_matrices(axis) for axis in range(3)]


def elementary(axis: int, a):
    """Rotation about a coordinate axis by angle a, with its first and second derivatives."""
    c, s = np.cos(a), np.sin(a)
    P, Q, K = _AXIS_MATRICES[axis]
    return P + c * Q + s * K, -s * Q + c * K, -c * Q - s * K


class CardanFrame:
    """A(theta), its first/second derivatives and K' for a Cardan sequence (complex-safe)."""

    def __init__(self, seq: str = "xyz") -> None:
        if len(seq) != 3 or any(c not in _AXES for c in seq) or seq[0] == seq[1] or \
                seq[1] == seq[2] or seq[0] == seq[2]:
            raise ValueError(f"Cardan sequence must be three distinct axes like 'xyz', got {seq!r}")
        self.seq = seq
        self.axes = [_AXES[c] for c in seq]

    def rotations(self, theta):
        return [elementary(ax, th) for ax, th in zip(self.axes, theta)]

    def matrix(self, theta) -> np.ndarray:
        """A(theta) alone (the derivatives of :meth:`rotations` left out, same numbers)."""
        R = []
        for ax, th in zip(self.axes, theta):
            P, Q, K = _AXIS_MATRICES[ax]
            R.append(P + np.cos(th) * Q + np.sin(th) * K)
        return R[0] @ R[1] @ R[2]

    def first_derivatives(self, theta) -> np.ndarray:
        """dA[k] = dA/dtheta_k (3, 3, 3)."""
        R = self.rotations(theta)
        return np.stack([(R[0][1] if k == 0 else R[0][0]) @ (R[1][1] if k == 1 else R[1][0])
                         @ (R[2][1] if k == 2 else R[2][0]) for k in range(3)])

    def derivatives(self, theta):
        """dA[k] = dA/dtheta_k (3, 3, 3) and ddA[k, l] (3, 3, 3, 3)."""
        R = self.rotations(theta)
        dtype = np.result_type(*[np.asarray(t) for t in theta], float)
        dA = np.zeros((3, 3, 3), dtype=dtype)
        ddA = np.zeros((3, 3, 3, 3), dtype=dtype)
        for k in range(3):
            f = [R[m][1] if m == k else R[m][0] for m in range(3)]
            dA[k] = f[0] @ f[1] @ f[2]
            for m in range(3):
                g = [R[n][0] for n in range(3)]
                if m == k:
                    g[k] = R[k][2]
                else:
                    g[k], g[m] = R[k][1], R[m][1]
                ddA[k, m] = g[0] @ g[1] @ g[2]
        return dA, ddA

    def body_rate_matrix(self, theta):
        """K'(theta) (w' = K' theta_dot) and dK'/dtheta_k (3, 3, 3)."""
        R = self.rotations(theta)
        e = np.eye(3)
        e1, e2, e3 = (e[a] for a in self.axes)
        R2, R3 = R[1][0], R[2][0]
        dR2, dR3 = R[1][1], R[2][1]
        Kp = np.stack([R3.T @ R2.T @ e1, R3.T @ e2, e3.astype(R3.dtype)], axis=1)
        dK = np.zeros((3, 3, 3), dtype=Kp.dtype)
        dK[1][:, 0] = R3.T @ dR2.T @ e1
        dK[2][:, 0] = dR3.T @ R2.T @ e1
        dK[2][:, 1] = dR3.T @ e2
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
        """6 residual rows at t_{n+1} for coordinates q (complex-safe)."""
        a = self.alpha
        if a is None:  # statics: no inertia
            qdd = qd = np.zeros_like(q)
        else:
            qdd, qd = a.acceleration_of(q), a.velocity_of(q)
        th, thd, thdd = q[3:], qd[3:], qdd[3:]
        Kp, dK = self.frame.body_rate_matrix(th)
        Kdot = np.einsum("kij,k->ij", dK, thd)
        w = Kp @ thd
        wdot = Kp @ thdd + Kdot @ thd
        Jw = self.J @ w
        F = np.zeros(3) if self.force is None else np.asarray(self.force(self.t), float)
        if self.gravity is not None:
            F = F + self.mass * self.gravity
        tau_body = np.zeros(3, dtype=Kp.dtype)
        if self.torque is not None:
            tau_body = self.frame.matrix(th).T @ np.asarray(self.torque(self.t), float)
        r_rows = self.mass * qdd[:3] - F
        wxJw = np.array([w[1] * Jw[2] - w[2] * Jw[1], w[2] * Jw[0] - w[0] * Jw[2],
                         w[0] * Jw[1] - w[1] * Jw[0]])
        th_rows = Kp.T @ (self.J @ wdot + wxJw - tau_body)
        return np.concatenate([r_rows, th_rows])

    def residual(self) -> np.ndarray:
        return self.residual_of(self.q).real

    def free(self) -> np.ndarray:
        """Indices of the coordinates that are not prescribed."""
        return np.array([k for k in range(6) if k not in self.prescribed], dtype=np.int64)

    def jacobian(self, columns: Sequence[int] | None = None) -> np.ndarray:
        """d(residual)/dq[columns] (default all 6) by complex-step differentiation (exact
        to round-off): (6, len(columns))."""
        h = 1e-30
        cols = range(6) if columns is None else columns
        Jm = np.zeros((6, len(cols)))
        for j, k in enumerate(cols):
            qc = self.q.astype(complex)
            qc[k] += 1j * h
            Jm[:, j] = self.residual_of(qc).imag / h
        return Jm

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
