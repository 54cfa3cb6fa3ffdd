"""The heated-plate simulations of Sec. 6: a plate and its heat model (``thermal.ThermalPlate``)
assembled into one simulation, monolithic (one Newton solve per step for [r, T] with the
coupled Jacobian of Eq. 69) or staggered (heat, then mechanics, in each step)."""
from __future__ import annotations

from .assembly import MonolithicSystem
from .integrators import AlphaParameters
from .model import Model
from .newton import NewtonSolver
from .plate import Plate
from .simulation import Simulation
from .thermal import ThermalPlate


def coupled_residuals(plate: Plate, thermal: ThermalPlate, alpha, gravity=None):
    """(unknowns, residuals) of the monolithic plate + heat system (Eq. 69)."""
    F_r = plate.dynamic_residual(alpha.acceleration, alpha.velocity, gravity=gravity)
    if not thermal.enabled:
        return [plate.r], [F_r]
    return [plate.r, thermal.T], [F_r, thermal.residual()]


def staggered_simulation(plate: Plate, thermal: ThermalPlate, alpha, bcs, gravity=None,
                         prefix: str = "rftc_"):
    """Per step: the heat equations with the configuration of the last step, then the
    plate's equations of motion with the new temperatures (Sec. 5 'traditional uncoupled
    method'; for comparison with the monolithic solve): a two-stage ``Simulation``."""
    thermal._require()
    heat = MonolithicSystem([thermal.T], [thermal.residual(thermal.integrator.r_n)])
    mech = MonolithicSystem(
        [plate.r], [plate.dynamic_residual(alpha.acceleration, alpha.velocity, gravity)], bcs)
    stages = [NewtonSolver(heat, prefix=prefix + "heat_"), NewtonSolver(mech, prefix=prefix)]
    return Simulation(mech, [alpha, thermal.integrator], before_step=[thermal.set_time],
                      stages=stages)


COUPLINGS = ("monolithic", "staggered")


def thermal_simulation(plate: Plate, thermal: ThermalPlate, bcs, rho_inf: float = 0.6,
                       coupling: str = "monolithic", gravity=None, prefix: str = "rftc_",
                       jacobian_reuse: str = "no"):
    """(simulation, generalized-alpha state, dofs) of a plate with its heat model, starting
    from rest with the consistent initial acceleration.

    ``coupling="monolithic"``: one SNES solve per step for [r, T] with the exact coupled
    Jacobian (Eq. 69); ``"staggered"``: heat with r_n, then mechanics (``staggered_simulation``).
    The RFC model (no temperatures) has the plate alone. ``jacobian_reuse``: the monolithic
    solve's Newton strategy (rftc_fem/newton.py; the command line's
    ``-<prefix>jacobian_reuse`` wins).
    """
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling must be one of {COUPLINGS}, got {coupling!r}")
    scene = Model(AlphaParameters(rho_inf))
    alpha = scene.plate(plate, gravity).alpha
    alpha.set_initial(acceleration=plate.initial_acceleration(list(bcs), gravity))
    dofs = plate.num_dofs + thermal.num_dofs
    if coupling == "staggered" and thermal.enabled:
        return staggered_simulation(plate, thermal, alpha, bcs, gravity, prefix), alpha, dofs
    scene.add(thermal)
    scene.fix(*bcs)
    return scene.finalize(prefix=prefix, newton_options={"jacobian_reuse": jacobian_reuse}), \
        alpha, dofs

