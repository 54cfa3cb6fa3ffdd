"""Time-dependent solar flux (eclipse entry, penumbra ramp) in the theta-method heat model.

A free plate with uniform fields (one element is exact: no conduction), sun on its upper
face (RFCT, alpha_0 = 0, alpha_m^+ = 1, alpha_m^- = 0). Per unit area the T0 equation is
rho c h dT0/dt = q^+ + q^- (Eqs. 42-46 with grad T0 = 0), q^+/- of Eq. (36). The flux is set
in ``before_step(t_new)``; the theta-method's load at t_n must be the flux of t_n.
"""
import numpy as np
import pytest
from mpi4py import MPI

from forms.heat import STEFAN_BOLTZMANN, ThermalMaterial
from forms.plate import PlateMaterial
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.plate import Plate, rectangle
from rftc_fem.probes import PlateProbes
from rftc_fem.simulation import Simulation
from rftc_fem.thermal import Sun, ThermalPlate

H, RHO, C, K = 0.01, 36.8, 921.0, 1.5   # paper Sec. 6.1 plate
RCH = RHO * C * H
S0 = 1067.0


def _run(thermal: ThermalPlate, flux, t_end: float, dt: float) -> np.ndarray:
    """Rows (t, T0, T1) of every step, with S(t_new) = flux(t_new) set before each step."""
    system = MonolithicSystem([thermal.T], [thermal.residual()])
    probes = PlateProbes(thermal.plate.mesh, {"P": (0.3, 0.2)}, thermal.quantities())
    rows = []

    def record(t):
        v = probes.values()
        rows.append([t, *v] if v is not None else None)

    def before(t):
        thermal.solar_flux.value = flux(t)

    record(0.0)
    st = Simulation(system, [thermal.integrator], before_step=before,
                    after_step=record).run(0.0, t_end, dt)
    assert st.status == "completed"
    return np.array(MPI.COMM_WORLD.bcast(rows if MPI.COMM_WORLD.rank == 0 else None, root=0))


def _plate() -> Plate:
    mat = PlateMaterial(E=1.93e9, nu=0.3, rho=RHO, thickness=H)
    return Plate(rectangle(MPI.COMM_WORLD, 1.0, 1.0, 1, 1), mat)


def test_penumbra_ramp_is_integrated_exactly():
    """No emission, S(t) = S0 (1 - t/t_r): T0 = S0 (t - t^2/(2 t_r))/(rho c h). The trapezoidal
    rule (theta = 1/2) is exact for a linear load -- only if the t_n term uses S(t_n); with
    S(t_{n+1}) on both ends T0 would lag by S0 dt t/(2 t_r rho c h) (0.16 K at t_r)."""
    t_r, dt = 2.0, 0.1
    th = ThermalPlate(_plate(), ThermalMaterial(K, C, absorptivity_bottom=0.0), model="rfct",
                      sun=Sun(S0))
    rows = _run(th, lambda t: S0 * max(0.0, 1.0 - t / t_r), t_r, dt)
    t, T0 = rows[:, 0], rows[:, 1]
    exact = S0 * (t - t**2 / (2.0 * t_r)) / RCH
    assert np.abs(T0 - exact).max() < 1e-9 * exact.max()


@pytest.mark.parametrize("theta", [0.5, 1.0])
def test_eclipse_entry_leaves_radiation_only(theta):
    """Sun switched off at t_s (S = S0 for t < t_s, 0 from t_s on), emission zeta = 0.5 on both
    faces, T_r = 290 K, T_a = 3 K. In every step after t_s the plate only radiates:
    rho c h dT0/dt = -sigma zeta ((T^+)^4 + (T^-)^4 - 2 T_a^4), T^+/- = T_r + T0 +/- h T1/2,
    i.e. -2 zeta sigma (T^4 - T_a^4) for T1 = 0. The step ending at t_s gets (1 - theta) of
    the absorbed flux (its t_n load), exactly."""
    zeta, T_r, T_a = 0.5, 290.0, 3.0
    t_s, dt = 1.0, 0.01
    mat = ThermalMaterial(K, C, absorptivity_bottom=0.0, emissivity_top=zeta,
                          emissivity_bottom=zeta, reference_temperature=T_r)
    th = ThermalPlate(_plate(), mat, model="rfct", sun=Sun(S0), theta=theta,
                      ambient_temperature=T_a)
    rows = _run(th, lambda t: S0 if t < t_s - 1e-9 else 0.0, t_s + 0.5, dt)
    t, T0, T1 = rows.T

    def emission(k):  # q^+ + q^- without the sun at row k (W/m^2)
        Tp, Tm = T_r + T0[k] + 0.5 * H * T1[k], T_r + T0[k] - 0.5 * H * T1[k]
        return -STEFAN_BOLTZMANN * zeta * (Tp**4 + Tm**4 - 2.0 * T_a**4)

    def rate(k):  # (T0_{k+1} - T0_k) / dt
        return (T0[k + 1] - T0[k]) / (t[k + 1] - t[k])

    s = int(np.argmin(np.abs(t - t_s)))
    # discrete balances: theta-weighted ends (exact for uniform fields)
    for k, absorbed in [(s - 2, S0), (s - 1, (1.0 - theta) * S0), (s, 0.0), (s + 10, 0.0)]:
        expected = (absorbed + theta * emission(k + 1) + (1 - theta) * emission(k)) / RCH
        assert rate(k) == pytest.approx(expected, rel=1e-9)
    # the continuous rate at t_s+ : radiation only, from the state at the switch
    T = T_r + T0[s]
    radiation_only = -2.0 * zeta * STEFAN_BOLTZMANN * (T**4 - T_a**4) / RCH
    assert rate(s) == pytest.approx(radiation_only, rel=2e-3)
    assert rate(s) < 0.0 < rate(s - 2)


def test_sun_rise_is_integrated_exactly_from_zero():
    """sun_rise = t_r: S(t) = S0 min(1, t/t_r), no emission. T0 = S0 t^2/(2 t_r rho c h)
    up to t_r and S0 (t - t_r/2)/(rho c h) after it, which the trapezoidal rule gives exactly
    (a linear load, the kink at a step boundary) -- only if the load at t_0 is S(0) = 0; the
    sun's flux S0 there would add S0 dt/(2 rho c h) to every later T0."""
    t_r, dt = 1.0, 0.05
    mat = ThermalMaterial(K, C, absorptivity_bottom=0.0)
    th = ThermalPlate(_plate(), mat, model="rfct", sun=Sun(S0), sun_rise=t_r)
    system = MonolithicSystem([th.T], [th.residual()])
    probes = PlateProbes(th.plate.mesh, {"P": (0.3, 0.2)}, th.quantities())
    rows = []

    def record(t: float) -> None:
        v = probes.values()
        rows.append([t, *([] if v is None else v)])

    sim = Simulation(system, [th.integrator], before_step=[th.set_time], after_step=[record])
    assert sim.run(0.0, 2.0 * t_r, dt).status == "completed"
    rows = MPI.COMM_WORLD.bcast(rows if MPI.COMM_WORLD.rank == 0 else None, root=0)
    t, T0 = np.array(rows)[:, 0], np.array(rows)[:, 1]
    exact = np.where(t <= t_r, S0 * t**2 / (2.0 * t_r), S0 * (t - 0.5 * t_r)) / RCH
    assert np.abs(T0 - exact).max() < 1e-9 * exact.max()
    with pytest.raises(ValueError, match="sun rise"):
        ThermalPlate(_plate(), mat, model="rfct", sun=Sun(S0), sun_rise=-1.0)
