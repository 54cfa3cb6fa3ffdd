"""The heated-plate simulations of Sec. 6: a plate and its heat model (``thermal.ThermalPlate``)
assembled into one simulation, monolithic (one Newton solve per step for [r, T] with the
coupled Jacobian of Eq. 69) or staggered (heat, then mechanics, in each step)."""
from __future__ import annotations

from .integrators import AlphaParameters
from .model import Model
from .plate import Plate
from .thermal import ThermalPlate


def coupled_residuals(plate: Plate, thermal: ThermalPlate, alpha, gravity=None):
    """(unknowns, residuals) of the monolithic plate + heat system (Eq. 69)."""
    F_r = plate.dynamic_residual(alpha.acceleration, alpha.velocity, gravity=gravity)
    if not thermal.enabled:
        return [plate.r], [F_r]
    return [plate.r, thermal.T], [F_r, thermal.residual()]


def thermal_simulation(plate: Plate, thermal: ThermalPlate, bcs, rho_inf: float = 0.6,
                       coupling: str = "monolithic", gravity=None, prefix: str = "rftc_",
                       jacobian_reuse: str = "no"):
    """(simulation, generalized-alpha state, dofs) of a plate with its heat model, starting
    from rest with the consistent initial acceleration.

    ``coupling="monolithic"``: one SNES solve per step for [r, T] with the exact coupled
    Jacobian (Eq. 69); ``"staggered"``: heat with r_n, then mechanics (``Model.finalize``).
    The RFC model (no temperatures) has the plate alone. ``jacobian_reuse``: the monolithic
    solve's Newton strategy (rftc_fem/newton.py; the command line's
    ``-<prefix>jacobian_reuse`` wins).
    """
    scene = Model(AlphaParameters(rho_inf))
    alpha = scene.plate(plate, gravity).alpha
    alpha.set_initial(acceleration=plate.initial_acceleration(list(bcs), gravity))
    scene.add(thermal)
    scene.fix(*bcs)
    sim = scene.finalize(prefix=prefix, newton_options={"jacobian_reuse": jacobian_reuse},
                         coupling=coupling)
    return sim, alpha, plate.num_dofs + thermal.num_dofs

