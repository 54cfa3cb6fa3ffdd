# # A cantilevered plate under solar heating: thermally induced vibration (paper Sec. 6.2,
# # Figs. 9-11)
#
# The plate of Sec. 6.1 (4 m x 2 m x 0.01 m) is clamped along x = 0 and heated from rest on
# its upper face. T1 reaches q+/(2 kbar) within tau = rho c h^2/(12 kbar) = 0.19 s, much
# faster than the first bending period (1.3 s): the thermal moment acts like a step load, and
# the plate vibrates about its thermally bent shape (w_tip ~ -alpha T1 l^2 / 2; a plate hotter
# on top bends away from the hot side, docs/model.md).
#
# `--flux constant` (Fig. 10, RFCT): q+ = q_T cos(alpha_0) with q_T = 1067 W/m^2,
# alpha_0 = 0, whatever the plate does: an undamped vibration of constant amplitude.
#
# `--flux coupled` (Fig. 11, RFTC): q_T = 2525 W/m^2 at alpha_0 = 65 deg (again
# q+ = 1067 W/m^2 on the flat plate), but the incidence follows the deformed normal
# n = r_x x r_y (Eqs. 37-39): q+ = q_T max(-n.s/|n|, 0). The sun's rays have an in-plane
# component along +x (`--sun-azimuth 0`: the sun stands over the clamped side). When the tip
# rises (w_x > 0) the upper face turns toward the sun, q+ grows, and T1 -- lagging the motion
# by about tau -- bends the tip back down: the lagged part of the thermal moment is in phase
# with the velocity and does positive work, so the amplitude grows (thermal flutter).
# `--sun-azimuth 180` (sun over the free end) reverses the lag's sign: the motion is damped.
#
# ```
# python scripts/cantilever_thermal.py --flux coupled
# python scripts/cantilever_thermal.py --flux constant --model linear
# mpirun -n 2 python scripts/cantilever_thermal.py --quick --flux coupled
# ```
#
# Outputs (README, "What a run writes"): probes.csv (P.T0, P.T1, P.w at the free corner P = (l, b)),
# summary.json (with the measured amplitude growth rate), fields.xdmf, temperature.png
# (Fig. 10a/11a), deflection.png (Fig. 10b/11b).
from __future__ import annotations

import argparse

import numpy as np
from mpi4py import MPI

from rftc_fem import cli
from rftc_fem.analysis import amplitude_growth
from rftc_fem.options import (add_flux_arguments, add_plate_arguments, apply_flux, build_plate,
                              thermal_material)
from rftc_fem.probes import PlateProbes
from rftc_fem.runner import Plot, SceneOutput, Stepping, run_scene
from rftc_fem.thermal import Sun, ThermalPlate
from rftc_fem.thermal_scene import thermal_simulation

T_END, DT = 30.0, 0.02


def main(args: argparse.Namespace) -> dict:
    """Run the scene of the parsed arguments; return the summary (with the growth rate)."""
    comm = MPI.COMM_WORLD
    plate = build_plate(comm, args)
    L, W = args.length, args.width

    # ## Heat model: constant incidence (RFCT) or the deformed normal (RFTC)
    sun = Sun(args.q_t, np.deg2rad(args.incidence), np.deg2rad(args.sun_azimuth))
    thermal = ThermalPlate(plate, thermal_material(args), model=args.thermal_model, sun=sun,
                           space=args.temperature_space, variant=args.heat_variant,
                           theta=args.theta, prescribed_bottom=args.q_bottom,
                           ambient_temperature=args.ambient_temperature)

    # ## Clamp along x = 0; monolithic (or staggered) generalized-alpha + theta-method
    clamp = plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))
    # (a Jacobian kept across steps: 2-7x faster at equal probes, docs/benchmarks.md)
    sim, alpha, dofs = thermal_simulation(plate, thermal, [clamp], rho_inf=args.rho_inf,
                                          coupling=args.coupling, jacobian_reuse="yes")

    # ## Probe P at the free corner, outputs
    probes = PlateProbes(plate.mesh, {"P": (L, W)},
                         {**thermal.quantities(), "w": plate.r[2] - plate.R[2]})
    output = SceneOutput(
        probe_names=probes.names, sample=probes.sample, plates=[plate],
        scalars={plate.name: thermal.quantities()},
        plots=[Plot("temperature.png", ["P.T1"], f"Cantilevered plate, {args.flux} flux",
                    ["T1 at P (K/m)"])] * thermal.enabled +
              [Plot("deflection.png", ["P.w"], f"Deflection at P, {args.model} model, "
                    f"{args.flux} flux", ["w at P (m)"])],
        switches={"model": args.model, "flux": args.flux, "thermal_model": args.thermal_model,
                  "heat_variant": args.heat_variant, "temperature_space": args.temperature_space,
                  "coupling": args.coupling, "nx": args.nx, "ny": args.ny,
                  "membrane": args.membrane, "q_t": args.q_t,
                  "incidence_deg": args.incidence, "sun_azimuth_deg": args.sun_azimuth,
                  "sun_direction": sun.direction, "rho_inf": args.rho_inf,
                  "theta": args.theta})
    # ## Checks: amplitude growth of P.w, mean deflection against -alpha T1 l^2 / 2
    def checks(d: dict[str, np.ndarray]) -> dict:
        t, w = d["t"], d["P.w"]
        rate, amp, ta, period = amplitude_growth(t, w, skip=args.skip)
        f1 = 1.875104**2 / (2 * np.pi * L**2) * np.sqrt(
            plate.material.bending_stiffness / (plate.material.rho * plate.material.thickness))
        result = {"growth_rate_per_s": rate, "growth_per_cycle": float(np.exp(rate * period)),
                  "amplitudes": amp, "period_s": period, "f1_beam_hz": f1,
                  "amplitude_first": float(amp[0]) if len(amp) else float("nan"),
                  "amplitude_last": float(amp[-1]) if len(amp) else float("nan")}
        if thermal.enabled:
            T1 = d["P.T1"][-1]
            beam = -args.alpha * T1 * L**2 / 2.0
            result["mean_w_over_beam_thermal_bending"] = float(np.mean(w[t > args.skip]) / beam)
        return {"checks": result}

    summary = run_scene("cantilever_thermal", sim, output, args.out,
                        Stepping.from_args(args), dofs,
                        write_every=args.write_every, progress=not args.no_progress, args=args,
                        extra=checks).summary
    if comm.rank == 0:
        result = summary["checks"]
        print(f"cantilever_thermal ({args.flux}, {args.model}): {summary['status']}, "
              f"{summary['steps']} steps, {summary['wall_time_s']:.1f} s")
        print(f"  amplitude growth {result['growth_rate_per_s']:.4g} 1/s "
              f"(x{result['growth_per_cycle']:.4f} per cycle), amplitude "
              f"{result['amplitude_first']:.4g} -> {result['amplitude_last']:.4g} m")
    return summary


def parser() -> argparse.ArgumentParser:
    p = cli.parser("Cantilevered plate under solar heating (paper Sec. 6.2)",
                   "cantilever_thermal", t_end=T_END, dt=DT)
    add_plate_arguments(p, nx=8, ny=4)
    add_flux_arguments(p)
    p.set_defaults(model="linear")  # Sec. 6.2: the linear model is accurate for the cantilever
    p.add_argument("--skip", type=cli.nonnegative, default=1.5,
                   help="seconds left out of the growth-rate fit (start-up)")
    p.add_argument("--write-every", type=cli.count, default=10, help="XDMF output every N steps")
    return p


def parse(argv=None) -> argparse.Namespace:
    """Parsed arguments with the --flux defaults and --quick applied."""
    args = cli.parse(parser(), argv, quick=dict(nx=4, ny=2, t_end=8.0))  # coarse, 6 periods
    apply_flux(args)
    return args


if __name__ == "__main__":
    cli.main(lambda: main(parse()))
