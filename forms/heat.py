r"""Heat conduction in a thin plate with solar radiation (paper Sec. 4, Eqs. 35-48), pure UFL.

Through the thickness T = T_r + T0 + z T1 (Eqs. 9, 41). Weighting Eq. (35) with
delta T = delta T0 + z delta T1 and integrating over z in [-h/2, h/2] gives, per unit area,

.. math::
    \rho c\,(b_0 \dot T_0\,\delta T_0 + b_1 \dot T_1\,\delta T_1)
    + \bar k\,(b_0 \nabla T_0\cdot\nabla\delta T_0 + b_1 \nabla T_1\cdot\nabla\delta T_1)
    + \bar k h\, T_1\,\delta T_1
    = h Q_T\,\delta T_0 + (q^+ + q^-)\,\delta T_0 + \tfrac h2 (q^+ - q^-)\,\delta T_1
    \quad (42-46)

* Galerkin weighting (default): b0 = h, b1 = int z^2 dz = h^3/12, so T1 has a capacity
  rho c h^3/12 and relaxes to its steady value with the time constant rho c h^2 / (12 kbar).
* Literal Eq. (47): b_k = int z^k dz, b0 = h, b1 = 0: the T1 equation is algebraic,
  kbar h T1 = (h/2)(q+ - q-).

The source term weight is int z^k dz for both (h for T0, 0 for T1 with a uniform Q_T).
Surface fluxes (36): q^\pm = c_s alpha_m^\pm xi^\pm S_0 + q_p^\pm
- sigma zeta^\pm ((T^\pm)^4 - T_a^4), T^\pm = T_r + T0 \pm (h/2) T1, with q_p a prescribed
absorbed flux and T_a the ambient (space) temperature (T_a = 0: emission into deep space, as
Eq. 36). View factors (37-39): xi^\pm = max(cos alpha^\pm, 0) with
cos alpha^+ = -n.s / |n| for the deformed normal n = r_x x r_y (RFTC) and cos alpha^- =
-cos alpha^+; for the constant-flux model (RFCT) alpha^+ = alpha_0, alpha^- = pi - alpha_0.
"""
from __future__ import annotations

from dataclasses import dataclass

import ufl

STEFAN_BOLTZMANN = 5.670374419e-8  # W/(m^2 K^4), CODATA 2018
VARIANTS = ("galerkin", "literal")


@dataclass(frozen=True)
class ThermalMaterial:
    """Thermal data of a plate (SI units, temperatures in K).

    ``absorptivity_*`` are alpha_m^+/- , ``emissivity_*`` zeta^+/- of Eq. (36);
    ``reference_temperature`` T_r is the absolute temperature of the stress-free state
    (T0 = T1 = 0), used only by the emission term.
    """

    conductivity: float
    specific_heat: float
    absorptivity_top: float = 1.0
    absorptivity_bottom: float = 1.0
    emissivity_top: float = 0.0
    emissivity_bottom: float = 0.0
    reference_temperature: float = 0.0

    def __post_init__(self) -> None:
        for name in ("conductivity", "specific_heat"):
            value = getattr(self, name)
            if not value > 0.0:
                raise ValueError(f"ThermalMaterial.{name} must be positive, got {value!r}")
        for name in ("absorptivity_top", "absorptivity_bottom", "emissivity_top",
                     "emissivity_bottom"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"ThermalMaterial.{name} must lie in [0, 1], got {value!r}")
        if not self.reference_temperature >= 0.0:
            raise ValueError("ThermalMaterial.reference_temperature must be >= 0 K, got "
                             f"{self.reference_temperature!r}")

    def diffusivity(self, rho: float) -> float:
        """kbar / (rho c)."""
        return self.conductivity / (rho * self.specific_heat)


def thickness_weights(h, variant: str = "galerkin"):
    """(b0, b1) weighting the capacity and in-plane conduction of T0 and T1 (Eq. 44-47)."""
    if variant == "galerkin":
        return h, h**3 / 12.0
    if variant == "literal":
        return h, 0.0
    raise ValueError(f"heat variant must be one of {VARIANTS}, got {variant!r}")


def surface_temperatures(T0, T1, h, T_ref):
    """Absolute face temperatures T^+, T^- = T_r + T0 +- (h/2) T1 (Eq. 36)."""
    return T_ref + T0 + 0.5 * h * T1, T_ref + T0 - 0.5 * h * T1


def cos_incidence(nbar, sun):
    """cos alpha^+, cos alpha^- of the deformed faces for sun rays along ``sun`` (Eq. 38).

    ``nbar`` = r_x x r_y (upper-face normal, Eq. 39), ``sun`` the unit vector of the rays
    (pointing from the sun to the plate); the lower face's normal is -nbar.
    """
    c = -ufl.dot(nbar, sun) / ufl.sqrt(ufl.dot(nbar, nbar))
    return c, -c


def view_factor(cos_alpha):
    """xi = cos alpha on the lit side, 0 in the back (Eq. 37); derivative 0 at the kink."""
    return ufl.max_value(cos_alpha, 0.0)


def surface_fluxes(T0, T1, h, mat, xi_top, xi_bottom, solar_flux,
                   shadow=1.0, prescribed_top=0.0, prescribed_bottom=0.0,
                   ambient_temperature=0.0, emission: bool | None = None):
    """(q^+, q^-): absorbed solar + prescribed flux - emission (Eq. 36), W/m^2 into the plate.

    ``mat``: a ThermalMaterial or an object with its attribute names holding UFL constants;
    ``emission``: whether the faces emit (None: from ``mat``'s float emissivities).
    """
    q_top = shadow * mat.absorptivity_top * xi_top * solar_flux + prescribed_top
    q_bot = shadow * mat.absorptivity_bottom * xi_bottom * solar_flux + prescribed_bottom
    if emission is None:
        emission = mat.emissivity_top > 0.0 or mat.emissivity_bottom > 0.0
    if emission:
        Tp, Tm = surface_temperatures(T0, T1, h, mat.reference_temperature)
        Ta4 = ambient_temperature**4
        q_top = q_top - STEFAN_BOLTZMANN * mat.emissivity_top * (Tp**4 - Ta4)
        q_bot = q_bot - STEFAN_BOLTZMANN * mat.emissivity_bottom * (Tm**4 - Ta4)
    return q_top, q_bot


def capacity(rate0, rate1, dT0, dT1, rho, c, h, variant: str = "galerkin"):
    """rho c (b0 T0dot dT0 + b1 T1dot dT1): the M_T pdot integrand (Eq. 44)."""
    b0, b1 = thickness_weights(h, variant)
    out = rho * c * b0 * rate0 * dT0
    if variant == "galerkin":
        out = out + rho * c * b1 * rate1 * dT1
    return out


def conduction_and_load(T0, T1, dT0, dT1, kbar, h, q_top, q_bottom, source=0.0,
                        variant: str = "galerkin"):
    """(R0, R1): the K_T p - F_T integrands tested with dT0 and with dT1 (Eqs. 45-46)."""
    b0, b1 = thickness_weights(h, variant)
    R0 = kbar * b0 * ufl.dot(ufl.grad(T0), ufl.grad(dT0)) \
        - (h * source + q_top + q_bottom) * dT0
    R1 = kbar * h * T1 * dT1 - 0.5 * h * (q_top - q_bottom) * dT1
    if variant == "galerkin":
        R1 = R1 + kbar * b1 * ufl.dot(ufl.grad(T1), ufl.grad(dT1))
    return R0, R1
