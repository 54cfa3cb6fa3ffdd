r"""Pointwise frictional contact law of the STS / STRS contact elements (paper Sec. 3).

Pure numpy, batched over any leading axes and complex-step safe (no ``abs``/``conj`` on
values that carry a derivative; branches are decided on real parts), so the Newton matrix of
a contact pair is the complex-step derivative of its residual, exact to round-off.

.. math::
    g_N = (r_S - r_P)\cdot n - \text{offset}                               \quad (20, 31)
    f_N = \varepsilon_N g_N n \quad (g_N \le 0)                            \quad (23)
    g_T = (I - nn^T)\,\Delta u_{cf}                                        \quad (24\text{--}26)
    f_T^{tr} = (I - nn^T) f_{Ta} - \varepsilon_T g_T                       \quad (27)
    f_T = f_T^{tr} \text{ if } \|f_T^{tr}\| \le \mu_s\|f_N\|
          \text{ else } \mu_d \|f_N\| f_T^{tr}/\|f_T^{tr}\|                   \quad (28)

The residual contribution of a contact point is w S_cfᵀ (f_N + f_T) (Eqs. 29, 33), with
u_cf = r_S − r_P: the slave gets + (f_N + f_T), the master − (f_N + f_T). Penetration
(g_N < 0) makes f_N point along −n in the residual, i.e. the force *on* the slave pushes it
out along n. Forces are tractions (N/m²); ε_N, ε_T are in N/m³.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactLaw:
    """Penalty parameters (N/m³) and Coulomb coefficients of a contact pair (Eqs. 23, 27-28)."""

    eps_n: float
    eps_t: float
    mu_s: float = 0.0
    mu_d: float | None = None  # default: mu_s

    def __post_init__(self) -> None:
        for name in ("eps_n", "eps_t"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"ContactLaw.{name} (penalty, N/m^3) must be positive, got {v!r}")
        if self.mu_d is None:
            object.__setattr__(self, "mu_d", self.mu_s)
        for name in ("mu_s", "mu_d"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"ContactLaw.{name} (friction coefficient) must be >= 0, got {v!r}")


# -- bicubic Hermite (BFS) basis, complex-safe ------------------------------------------
# cubic Hermite functions on [0, 1] (value at 0, slope at 0, value at 1, slope at 1) and
# their first two derivatives as coefficients of 1, t, t^2, t^3: (3, 4, 4)
_HERMITE = np.array([
    [[1, 0, -3, 2], [0, 1, -2, 1], [0, 0, 3, -2], [0, 0, -1, 1]],
    [[0, -6, 6, 0], [1, -4, 3, 0], [0, 6, -6, 0], [0, -2, 3, 0]],
    [[-6, 12, 0, 0], [-4, 6, 0, 0], [6, -12, 0, 0], [-2, 6, 0, 0]]], dtype=float)


def _hermite(t):
    """Cubic Hermite functions on [0, 1] with derivatives 0..2: arrays (3, 4, ...) for
    [value at 0, slope at 0, value at 1, slope at 1]. Horner's rule on a contiguous t:
    neither a BLAS call nor a strided complex product, whose rounding depends on where the
    arrays sit in memory, so the same t gives the same bits in every process."""
    t = np.ascontiguousarray(t)
    c = _HERMITE.reshape((3, 4) + (1,) * t.ndim + (4,))
    out = c[..., 3] * t + c[..., 2]
    for j in (1, 0):
        out = out * t + c[..., j]
    return out


# per basis function 4 v + k (vertex v at (a, b), DOF k: value, d/dxi, d/deta, d2/dxi deta):
# index into _hermite's second axis for xi and for eta
_VA = [0, 1, 0, 1]
_VB = [0, 0, 1, 1]
_IXI = np.array([2 * _VA[v] + (k in (1, 3)) for v in range(4) for k in range(4)])
_IETA = np.array([2 * _VB[v] + (k in (2, 3)) for v in range(4) for k in range(4)])
# Basix derivative order (0,0) (1,0) (0,1) (2,0) (1,1) (0,2)
_DXI = np.array([0, 1, 0, 2, 1, 0])
_DETA = np.array([0, 0, 1, 0, 1, 2])


def bfs_basis(xi, eta):
    """BFS basis (6, ..., 16): values and reference derivatives in Basix order at (xi, eta)."""
    Hx, He = _hermite(xi), _hermite(eta)
    out = Hx[_DXI][:, _IXI] * He[_DETA][:, _IETA]               # (6, 16, ...)
    return np.moveaxis(out, 1, -1)


# Hermite -> Bernstein on [0, 1]: control points P0 = p0, P1 = p0 + m0/3, P2 = p1 - m1/3,
# P3 = p1 from [value at 0, slope at 0, value at 1, slope at 1]
_H2B = np.array([[1.0, 0.0, 0.0, 0.0], [1.0, 1.0 / 3, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0 / 3],
                 [0.0, 0.0, 1.0, 0.0]])
_NET = np.einsum("ai,bi->abi", _H2B[:, _IXI], _H2B[:, _IETA]).reshape(16, 16)


def control_net(q):
    """The 16 Bézier control points (..., 16, 3) of BFS patches q (..., 16, 3): each bicubic
    patch lies in their convex hull, so their bounding box bounds the patch."""
    return np.matmul(_NET, q)


def surface(basis, q):
    """r and its reference derivatives (6, ..., 3) from basis (6, ..., 16), q (..., 16, 3)."""
    return np.einsum("d...i,...ic->d...c", basis, q)


def dot(a, b):
    return np.sum(a * b, axis=-1)


def norm(a):
    """Euclidean norm without conjugation (complex-step safe; not at a = 0)."""
    return np.sqrt(dot(a, a))


def tangential_projector(n):
    """I - n nᵀ (..., 3, 3)."""
    return np.eye(3) - n[..., :, None] * n[..., None, :]


# -- the law -------------------------------------------------------------------------
def normal_gap(r_s, r_p, n, offset):
    """g_N = (r_S - r_P)·n - offset (Eqs. 20, 31)."""
    return dot(r_s - r_p, n) - offset


def normal_force(g_n, n, eps_n):
    """f_N = eps_N g_N n (Eq. 23), zero where g_N > 0."""
    active = np.real(g_n) <= 0.0
    return np.where(active[..., None], eps_n * g_n[..., None] * n, 0.0)


def trial_force(f_ta, n, du, eps_t):
    """f_T^tr = (I - nnᵀ) f_Ta - eps_T g_T with g_T = (I - nnᵀ) Δu_cf (Eqs. 26-27)."""
    P = tangential_projector(n)
    return np.einsum("...ij,...j->...i", P, f_ta - eps_t * du)


def return_mapping(f_tr, fn_norm, mu_s, mu_d):
    """Coulomb return mapping (Eq. 28). Returns (f_T, slipping)."""
    ftr2 = np.real(dot(f_tr, f_tr))
    slipping = ftr2 > (mu_s * np.real(fn_norm)) ** 2
    safe = np.where(slipping[..., None], f_tr, 1.0)
    scale = mu_d * fn_norm / norm(safe)
    f_t = np.where(slipping[..., None], scale[..., None] * f_tr, f_tr)
    return f_t, slipping


def contact_traction(r_s, r_p, n, offset, du, f_ta, law: ContactLaw):
    """Traction f_N + f_T of contact points and their state.

    ``du`` is Δu_cf of Eq. (24) (the relative displacement of the slave point with respect to
    the master material point it touched at the last accepted step), ``f_ta`` the tangential
    traction then. Returns (f, g_N, f_T, active, slipping).
    """
    g_n = normal_gap(r_s, r_p, n, offset)
    active = np.real(g_n) <= 0.0
    f_n = normal_force(g_n, n, law.eps_n)
    f_tr = trial_force(f_ta, n, du, law.eps_t)
    f_t, slipping = return_mapping(f_tr, -law.eps_n * g_n, law.mu_s, law.mu_d)
    f_t = np.where(active[..., None], f_t, 0.0)
    return f_n + f_t, g_n, f_t, active, slipping & active
