r"""ANCF Kirchhoff thin plate with thermoelasticity (paper Sec. 2, Eqs. 3-17), pure UFL.

Mid-surface position r(x, y) in material coordinates (x, y) of the flat, unstressed plate.

.. math::
    \varepsilon_0 = [\tfrac12(r_x\cdot r_x-1),\ \tfrac12(r_y\cdot r_y-1),\ r_x\cdot r_y],\quad
    \kappa = \tfrac1n[r_{xx}\cdot\bar n,\ r_{yy}\cdot\bar n,\ 2r_{xy}\cdot\bar n],\quad
    \bar n = r_x\times r_y \quad (6, 14)

Strain at height z: eps = eps0 - z kappa (5); temperature change T0 + z T1 (9); thermal strain
alpha_T (T0 + z T1) (3). Integrating Eq. (4) over the thickness gives the energy density

.. math::
    W = \tfrac h2 (\varepsilon_0-\alpha_T T_0)^T D (\varepsilon_0-\alpha_T T_0)
      + \tfrac{h^3}{24} (\kappa+\alpha_T T_1)^T D (\kappa+\alpha_T T_1)

whose variation is Eq. (10)-(15). Note the sign of the T1 term: with eps = eps0 - z kappa
(Eq. 5) a plate hotter on its upper side (T1 > 0) is stress free at kappa = -alpha T1, i.e.
it bends away from the hot side; Eq. (10) as printed has the opposite sign, which is not
consistent with Eqs. (4), (5) and (9). We follow Eqs. (4), (5), (9).
"""
from __future__ import annotations

from dataclasses import dataclass

import ufl


@dataclass(frozen=True)
class PlateMaterial:
    """Isotropic plate data (SI units). ``damping`` is mu of C = mu M (Eq. 17)."""

    E: float
    nu: float
    rho: float
    thickness: float
    alpha_x: float = 0.0
    alpha_y: float = 0.0
    damping: float = 0.0

    def __post_init__(self) -> None:
        for name in ("E", "nu", "rho", "thickness", "alpha_x", "alpha_y", "damping"):
            # plain floats: a numpy scalar times a UFL vector would become an object array
            object.__setattr__(self, name, float(getattr(self, name)))
        for name in ("E", "rho", "thickness"):
            value = getattr(self, name)
            if not value > 0.0:
                raise ValueError(f"PlateMaterial.{name} must be positive, got {value!r}")
        if not -1.0 < self.nu < 0.5:
            raise ValueError(f"PlateMaterial.nu must lie in (-1, 0.5), got {self.nu!r}")
        if self.damping < 0.0:
            raise ValueError(f"PlateMaterial.damping must be >= 0, got {self.damping!r}")

    @property
    def bending_stiffness(self) -> float:
        """D = E h^3 / (12 (1 - nu^2))."""
        return self.E * self.thickness**3 / (12.0 * (1.0 - self.nu**2))


def modulus_matrix(E, nu):
    """Plane-stress modulus D for [e_xx, e_yy, gamma_xy] (Eq. 4)."""
    c = E / (1.0 - nu**2)
    return c * ufl.as_matrix([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]])


def slopes(r):
    """r_x, r_y (columns of grad r)."""
    g = ufl.grad(r)
    return g[:, 0], g[:, 1]


def normal(r):
    """Unnormalised mid-surface normal n_bar = r_x x r_y (Eq. 14)."""
    rx, ry = slopes(r)
    return ufl.cross(rx, ry)


def unit_normal(r):
    """n = n_bar / |n_bar|."""
    nb = normal(r)
    return nb / ufl.sqrt(ufl.dot(nb, nb))


def membrane_strain(r):
    """Green-Lagrange in-plane strain eps0 (Eq. 6)."""
    rx, ry = slopes(r)
    return ufl.as_vector([0.5 * (ufl.dot(rx, rx) - 1.0), 0.5 * (ufl.dot(ry, ry) - 1.0),
                          ufl.dot(rx, ry)])


def curvature(r):
    """Kirchhoff curvature vector kappa (Eq. 6)."""
    H = ufl.grad(ufl.grad(r))
    n = unit_normal(r)
    return ufl.as_vector([ufl.dot(H[:, 0, 0], n), ufl.dot(H[:, 1, 1], n),
                          2.0 * ufl.dot(H[:, 0, 1], n)])


def linear_strains(u, R):
    """Small-deformation strains about a flat reference map R: the paper's "linear model".

    eps0 = [R_x.u_x, R_y.u_y, R_x.u_y + R_y.u_x], kappa = [u_xx.N, u_yy.N, 2 u_xy.N].
    """
    Rx, Ry = slopes(R)
    gu = ufl.grad(u)
    ux, uy = gu[:, 0], gu[:, 1]
    H = ufl.grad(gu)
    N = unit_normal(R)
    eps0 = ufl.as_vector([ufl.dot(Rx, ux), ufl.dot(Ry, uy), ufl.dot(Rx, uy) + ufl.dot(Ry, ux)])
    kappa = ufl.as_vector([ufl.dot(H[:, 0, 0], N), ufl.dot(H[:, 1, 1], N),
                           2.0 * ufl.dot(H[:, 0, 1], N)])
    return eps0, kappa


def elastic_strains(eps0, kappa, alpha=None, T0=None, T1=None):
    """The mechanical parts (eps0 - alpha T0, kappa + alpha T1) of the strains (Eqs. 9, 10)."""
    em = eps0
    eb = kappa
    if alpha is not None:
        if T0 is not None:
            em = em - alpha * T0
        if T1 is not None:
            eb = eb + alpha * T1
    return em, eb


def strain_energy_density(eps0, kappa, E, nu, h, alpha=None, T0=None, T1=None):
    """W of the module docstring (from Eqs. 4, 5, 9, 10); alpha = [alpha_x, alpha_y, 0]."""
    D = modulus_matrix(E, nu)
    em, eb = elastic_strains(eps0, kappa, alpha, T0, T1)
    return 0.5 * h * ufl.dot(em, ufl.dot(D, em)) + h**3 / 24.0 * ufl.dot(eb, ufl.dot(D, eb))


def strain_energy_terms(eps0, kappa, E, nu, h, alpha=None, T0=None, T1=None):
    """W split as (W_n, W_s, W_b): the membrane energy of the normal strains
    [eps0_xx, eps0_yy] (with their Poisson coupling), that of the shear strain eps0_xy, and
    the bending energy; W_n + W_s + W_b = W of :func:`strain_energy_density`. Integrating
    W_n with fewer points than the others is the selective rule of ``Plate(membrane=
    "reduced")``."""
    D = modulus_matrix(E, nu)
    em, eb = elastic_strains(eps0, kappa, alpha, T0, T1)
    en = ufl.as_vector([em[0], em[1], 0.0])
    W_n = 0.5 * h * ufl.dot(en, ufl.dot(D, en))
    W_s = 0.5 * h * D[2, 2] * em[2] ** 2
    W_b = h**3 / 24.0 * ufl.dot(eb, ufl.dot(D, eb))
    return W_n, W_s, W_b


def stresses(eps0, kappa, E, nu, h, z, alpha=None, T0=None, T1=None):
    """Plane stress [s_xx, s_yy, s_xy] at height z (Eq. 4 integrand)."""
    D = modulus_matrix(E, nu)
    e = eps0 - z * kappa
    if alpha is not None:
        dT = (T0 if T0 is not None else 0.0) + z * (T1 if T1 is not None else 0.0)
        e = e - alpha * dT
    s = ufl.dot(D, e)
    return s


def von_mises(s):
    """Plane-stress von Mises stress of [s_xx, s_yy, s_xy]."""
    return ufl.sqrt(s[0]**2 - s[0] * s[1] + s[1]**2 + 3.0 * s[2]**2)


def kinetic_energy_density(v, rho, h):
    """(1/2) rho h v.v: kinetic energy per unit area (mass matrix of Eq. 17)."""
    return 0.5 * rho * h * ufl.dot(v, v)


def inertia_residual(acc, vel, dr, rho, h, mu):
    """delta q^T (M q_dd + C q_d) with C = mu M (Eq. 17)."""
    return rho * h * ufl.dot(acc + mu * vel, dr)


def gravity_work(g, dr, rho, h):
    """delta q^T Q_g integrand: rho h g . delta r (Eq. 17)."""
    return rho * h * ufl.dot(g, dr)
