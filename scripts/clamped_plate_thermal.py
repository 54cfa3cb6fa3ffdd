# # A plate clamped at two sides under a heat flux (paper Sec. 6.1, Figs. 6-8)
#
# The plate l x b x h = 4 m x 2 m x 0.01 m is clamped along its two short sides (x = 0 and
# x = l) and heated on its upper face by q+ = q_T cos(alpha_0) = 1067 W/m^2 (alpha_0 = 0,
# constant incidence: the RFCT flux), q- = 0, no emission, from T0 = T1 = 0 at rest.
#
# Heat (Eqs. 42-48, Galerkin weighting by default, theta-method Eqs. 66-68):
#
#     rho c h T0dot = q+ + q-                       -> T0 = q t / (rho c h), linear in t
#     rho c h^3/12 T1dot + kbar h T1 = h/2 (q+ - q-) -> T1 -> q / (2 kbar), tau = rho c h^2/(12 kbar)
#
# (Fig. 7). Mechanics (Eqs. 10-17, generalized-alpha): the clamps hold the plate's length, so
# T0 makes a compressive membrane force E h alpha T0 / (1 - nu); above the buckling
# temperature (about pi^2 h^2 / (3 alpha l^2) = 0.9 K for a strip, reached in 0.3 s) the
# nonlinear plate softens and deflects by about (2 l / pi) sqrt(alpha (T0 - T_cr)); the
# linear model has no geometric stiffness and only bends a little under T1 (Fig. 8).
#
# ```
# python scripts/clamped_plate_thermal.py --model nonlinear
# python scripts/clamped_plate_thermal.py --model linear --out results/clamped_linear
# mpirun -n 2 python scripts/clamped_plate_thermal.py --quick -rftc_snes_monitor
# ```
#
# Outputs (README, "What a run writes"): probes.csv (P.T0, P.T1, P.w at the centre P), summary.json,
# fields.xdmf (displacement, T0, T1, von Mises), temperature.png (Fig. 7), deflection.png
# (Fig. 8). The script ends by comparing T0 and T1 at P with the closed forms above.
from __future__ import annotations

import argparse

import numpy as np
from mpi4py import MPI

from rftc_fem import cli
from rftc_fem.options import add_plate_arguments, build_plate, thermal_material
from rftc_fem.probes import PlateProbes
from rftc_fem.runner import Plot, SceneOutput, Stepping, run_scene
from rftc_fem.thermal import Sun, ThermalPlate
from rftc_fem.thermal_scene import thermal_simulation

T_END, DT = 10.0, 0.01


def main(args: argparse.Namespace) -> dict:
    """Run the scene of the parsed arguments; return the summary (with the checks)."""
    comm = MPI.COMM_WORLD
    plate = build_plate(comm, args)
    L, W = args.length, args.width

    # ## Heat model: q+ = q_T cos(alpha_0), constant incidence (RFCT) unless --flux coupled
    thermal = ThermalPlate(plate, thermal_material(args), model=args.thermal_model,
                           sun=Sun(args.q_t, np.deg2rad(args.incidence)),
                           space=args.temperature_space, variant=args.heat_variant,
                           theta=args.theta, prescribed_bottom=args.q_bottom,
                           ambient_temperature=args.ambient_temperature)

    # ## Clamps on the two short sides: r, r_x, r_y, r_xy held
    clamp = plate.fix(plate.vertices_where(
        lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], L)))
    # (a Jacobian kept across steps: 2-7x faster at equal probes, docs/benchmarks.md)
    sim, alpha, dofs = thermal_simulation(plate, thermal, [clamp], rho_inf=args.rho_inf,
                                          coupling=args.coupling, jacobian_reuse="yes")

    # ## Probe P at the centre, outputs
    probes = PlateProbes(plate.mesh, {"P": (0.5 * L, 0.5 * W)},
                         {**thermal.quantities(), "w": plate.r[2] - plate.R[2]})
    output = SceneOutput(
        probe_names=probes.names, sample=probes.sample, plates=[plate],
        scalars={plate.name: thermal.quantities()},
        plots=[Plot("temperature.png", ["P.T0", "P.T1"], "Plate clamped at two sides (Fig. 7)",
                    ["T0 at P (K)", "T1 at P (K/m)"])] * thermal.enabled +
              [Plot("deflection.png", ["P.w"], f"Deflection at P, {args.model} model (Fig. 8)",
                    ["w at P (m)"])],
        switches={"model": args.model, "thermal_model": args.thermal_model,
                  "heat_variant": args.heat_variant, "temperature_space": args.temperature_space,
                  "coupling": args.coupling, "nx": args.nx, "ny": args.ny,
                  "membrane": args.membrane, "q_t": args.q_t,
                  "incidence_deg": args.incidence, "rho_inf": args.rho_inf,
                  "theta": args.theta})
    # ## Checks against the closed forms of the header (valid without emission)
    def closed_forms(d: dict[str, np.ndarray]) -> dict:
        m, th = plate.material, thermal.material
        q_top = args.absorptivity_top * args.q_t * max(np.cos(np.deg2rad(args.incidence)), 0.0)
        t = sim.stats.t
        tau = m.rho * th.specific_heat * m.thickness**2 / (12.0 * th.conductivity)
        T0_ref = (q_top + args.q_bottom) * t / (m.rho * th.specific_heat * m.thickness)
        T1_ref = (q_top - args.q_bottom) / (2.0 * th.conductivity)
        if args.heat_variant == "galerkin":
            T1_ref *= 1.0 - np.exp(-t / tau)
        final = {name: values[-1] for name, values in d.items()}
        return {"checks": {"T0_over_closed_form": final.get("P.T0", np.nan) / T0_ref,
                           "T1_over_closed_form": final.get("P.T1", np.nan) / T1_ref,
                           "w_final": final["P.w"],
                           "T_cr_strip_nu0": np.pi**2 * m.thickness**2 / (3.0 * args.alpha * L**2)}}

    summary = run_scene("clamped_plate_thermal", sim, output, args.out,
                        Stepping.from_args(args), dofs, write_every=args.write_every,
                        progress=not args.no_progress, args=args, extra=closed_forms).summary
    if comm.rank == 0:
        checks = summary["checks"]
        print(f"clamped_plate_thermal ({args.model}): {summary['status']}, "
              f"{summary['steps']} steps, {summary['wall_time_s']:.1f} s")
        print(f"  T0(P)/[q t/(rho c h)] = {checks['T0_over_closed_form']:.8f}, "
              f"T1(P)/closed form = {checks['T1_over_closed_form']:.6f}, "
              f"w(P) = {checks['w_final']:.5g} m")
    return summary


def parser() -> argparse.ArgumentParser:
    p = cli.parser("Plate clamped at two sides under a heat flux (paper Sec. 6.1)",
                   "clamped_plate_thermal", t_end=T_END, dt=DT)
    add_plate_arguments(p, nx=16, ny=8)
    g = p.add_argument_group("heat load (paper Sec. 6.1)")
    g.add_argument("--q-t", type=cli.nonnegative, default=1067.0, help="q_T, the solar flux (W/m^2)")
    g.add_argument("--incidence", type=cli.finite, default=0.0, help="alpha_0 (degrees)")
    g.add_argument("--thermal-model", choices=("rfct", "rftc", "rfc"), default="rfct",
                   help="constant incidence (rfct), deformed normal (rftc), no heat (rfc)")
    p.add_argument("--write-every", type=cli.count, default=10, help="XDMF output every N steps")
    return p


if __name__ == "__main__":
    cli.main(lambda: main(cli.parse(parser(), quick=dict(nx=8, ny=4, t_end=1.0, dt=0.02))))
