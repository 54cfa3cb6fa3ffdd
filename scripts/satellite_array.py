# # A satellite with a solar array in sunlight: thermally induced vibration (paper Sec. 7.1.1,
# # 7.1.2; Figs. 12-15, Table 1)
#
# A free-floating cube hub (2 m, 2000 kg, J = 200 kg m^2) carries an 8 m x 1 m x 0.01 m
# array clamped along its root edge to the face x = 1 m (Clamp: positions and all slopes of
# the root nodes follow the hub, Lagrange multipliers, Eqs. 49-52). Sunlight
# s = [sin a0, 0, -cos a0] (Sec. 7.1) heats the upper face: absorbed flux
# alpha_m xi+ S0 with xi+ = max(-n.s/|n|, 0) from the deformed normal n = r_x x r_y (RFTC,
# Eqs. 36-39) or from the constant angle a0 (RFCT); both faces emit sigma zeta (T_r + T0 +-
# h/2 T1)^4 to 0 K space; T_r = 273 K. RFC has no thermal effects. Hub coordinates
# (centroid, Cardan angles), array positions, temperatures and multipliers are solved in one
# Newton per step (Eq. 69).
#
# Table 1 does not survive in the paper's text with the value of the initial angle of
# incidence; we take a0 = 65 deg (the angle of Sec. 6.2) and make it a switch.
#
# ```
# python scripts/satellite_array.py --model rftc
# python scripts/satellite_array.py --model rfct --solar-angle 45
# python scripts/satellite_array.py --study            # the three sweeps of Fig. 15
# mpirun -n 2 python scripts/satellite_array.py --quick
# ```
#
# Probes (README, "What a run writes"): P.w (deflection of the free corner P in the hub's z_c
# direction, Eq. 53), P.T1, hub.vz (centroid velocity along z), hub.wy (angular velocity
# about y_c), clamp.residual (max |Phi|). Plots like Figs. 13-14 (and Fig. 15 with --study).
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from mpi4py import MPI

from forms.heat import ThermalMaterial
from forms.plate import PlateMaterial
from rftc_fem import cli, io
from rftc_fem.pictures import PlateSampler, render
from rftc_fem.runner import Plot, SceneOutput, run_scene
from rftc_fem.spacecraft import satellite
from rftc_fem.tables import TABLE1
from forms.heat import VARIANTS
from rftc_fem.thermal import DEFAULT_SPACE, SPACES, Sun

def add_arguments(p: argparse.ArgumentParser) -> None:
    """Table 1 data and model switches shared with maneuver.py."""
    d = TABLE1
    p.add_argument("--model", choices=("rftc", "rfct", "rfc"), default="rftc",
                   help="RFTC: incidence from the deformed normal; RFCT: constant; RFC: no heat")
    p.add_argument("--solar-angle", type=cli.finite, default=d["solar_angle_deg"], help="a0 (deg)")
    p.add_argument("--specific-heat", type=cli.positive, default=d["specific_heat"],
                   help="c (J/kg/K)")
    p.add_argument("--damping", type=cli.nonnegative, default=d["damping"], help="mu (1/s)")
    p.add_argument("--E", type=cli.positive, default=d["E"], help="Young's modulus (Pa)")
    p.add_argument("--nu", type=cli.poisson_ratio, default=d["nu"], help="Poisson ratio")
    p.add_argument("--rho", type=cli.positive, default=d["rho"], help="density (kg/m^3)")
    p.add_argument("--thickness", type=cli.positive, default=d["thickness"], help="h (m)")
    p.add_argument("--alpha", type=cli.finite, default=d["alpha"],
                   help="thermal expansion (1/K)")
    p.add_argument("--conductivity", type=cli.positive, default=d["conductivity"],
                   help="kbar (W/m/K)")
    p.add_argument("--solar-flux", type=cli.nonnegative, default=d["S0"], help="S0 (W/m^2)")
    p.add_argument("--absorptivity", type=cli.unit_interval, default=d["absorptivity"],
                   help="alpha_m of both faces")
    p.add_argument("--emissivity", type=cli.unit_interval, default=d["emissivity"],
                   help="zeta of both faces")
    p.add_argument("--reference-temperature", type=cli.nonnegative, default=d["T_ref"],
                   help="T_r (K)")
    p.add_argument("--length", type=cli.positive, default=d["length"], help="array length (m)")
    p.add_argument("--width", type=cli.positive, default=d["width"], help="array width (m)")
    p.add_argument("--nx", type=cli.count, default=16, help="elements along the length")
    p.add_argument("--ny", type=cli.count, default=2, help="elements across the width")
    p.add_argument("--rho-inf", type=cli.unit_interval, default=0.6,
                   help="generalized-alpha rho_inf")
    p.add_argument("--write-every", type=cli.count, default=10, help="XDMF every N steps")
    p.add_argument("--pictures", type=cli.nonnegative, nargs="*", default=None,
                   help="times (s) of PNG pictures of the deformed system (no value: none)")
    p.add_argument("--sun-azimuth", type=cli.finite, default=0.0,
                   help="direction of the rays' in-plane component (deg from +x; 0: the sun "
                        "stands over the hub side)")
    p.add_argument("--shadow", choices=("on", "off"), default="off",
                   help="shadows of the other bodies on the plates (c_s, Eq. 36); the hub's covers "
                        "the array's root x < 1 + tan(a0) m when the sun stands over the hub side")
    p.add_argument("--heat-variant", choices=VARIANTS, default="galerkin",
                   help="T1 equation: galerkin (z-weighted) or literal (Eq. 47, b1 = 0)")
    p.add_argument("--theta", type=cli.unit_interval, default=0.5, help="theta-method theta")
    p.add_argument("--temperature-space", choices=SPACES, default=DEFAULT_SPACE,
                   help="space of [T0, T1]")
    p.add_argument("--hub-mass", type=cli.positive, default=d["hub_mass"], help="hub mass (kg)")
    p.add_argument("--hub-inertia", type=cli.positive, nargs=3, default=list(d["hub_inertia"]),
                   metavar=("JX", "JY", "JZ"), help="hub inertia in its frame (kg m^2)")


def materials(args):
    plate = PlateMaterial(E=args.E, nu=args.nu, rho=args.rho, thickness=args.thickness,
                          alpha_x=args.alpha, alpha_y=args.alpha, damping=args.damping)
    heat = ThermalMaterial(args.conductivity, args.specific_heat,
                           absorptivity_top=args.absorptivity,
                           absorptivity_bottom=args.absorptivity,
                           emissivity_top=args.emissivity, emissivity_bottom=args.emissivity,
                           reference_temperature=args.reference_temperature)
    return plate, heat


def run(args: argparse.Namespace, out: Path, scene: str = "satellite_array",
        prescribed_motion=None, plots=None, picture_times=()) -> dict:
    """Build and run one satellite scene; returns the summary."""
    comm = MPI.COMM_WORLD
    plate_mat, heat_mat = materials(args)
    sun = Sun(args.solar_flux, np.deg2rad(args.solar_angle), np.deg2rad(args.sun_azimuth))
    sat = satellite(comm, plate_mat, heat_mat, args.model, sun, args.length, args.width,
                    args.nx, args.ny, rho_inf=args.rho_inf, prescribed_motion=prescribed_motion,
                    temperature_space=args.temperature_space, variant=args.heat_variant,
                    theta=args.theta, hub_mass=args.hub_mass, hub_inertia=tuple(args.hub_inertia),
                    shadowing=args.shadow == "on")
    plate = sat.parts.plate
    sampler = PlateSampler(plate, plate.von_mises(0.5 * plate.material.thickness))

    def picture(t: float, path: Path) -> None:
        hub = sat.parts.hub
        render(path, [sampler], [(hub.q[:3], (2.0, 2.0, 2.0), hub.rotation())],
               title=f"{scene} {args.model.upper()}  t = {t:.1f} s", scalar_name="von Mises top (Pa)")

    output = SceneOutput(
        probe_names=sat.probe_names, sample=sat.sample, plates=[sat.parts.plate],
        picture_times=picture_times, picture=picture,
        scalars={sat.parts.plate.name: {**sat.thermal.quantities(), **(
            {"c_s": sat.thermal.shadow} if sat.shadow is not None else {})}},
        plots=plots if plots is not None else [
            Plot("deflection_temperature.png", ["P.w"] + ["P.T1"] * sat.thermal.enabled,
                 f"Satellite and array, {args.model.upper()} (Fig. 13)",
                 ["w at P (m)"] + ["T1 at P (K/m)"] * sat.thermal.enabled),
            Plot("hub.png", ["hub.vz", "hub.wy"], f"Hub motion, {args.model.upper()} (Fig. 14)",
                 ["v_z (m/s)", "omega_y (rad/s)"])],
        switches={"model": args.model, "solar_angle_deg": args.solar_angle,
                  "specific_heat": args.specific_heat, "damping": args.damping,
                  "nx": args.nx, "ny": args.ny, "rho_inf": args.rho_inf,
                  "heat_variant": args.heat_variant, "theta": args.theta,
                  "shadow": args.shadow, "hub_mass": args.hub_mass,
                  "hub_inertia": list(args.hub_inertia),
                  "temperature_space": sat.thermal.space_name if sat.thermal.enabled else None,
                  "sun_direction": sun.direction})
    summary = run_scene(scene, sat.simulation, output, out, args.t_end, args.dt, sat.dofs,
                        write_every=args.write_every, progress=not args.no_progress,
                        tol=args.tol, args=args)
    summary["max_constraint_residual"] = _column_max(out, "clamp.residual")
    io.write_summary(out / "summary.json", summary)
    return summary


def _column_max(out: Path, name: str) -> float | None:
    comm = MPI.COMM_WORLD
    value = None
    if comm.rank == 0:
        d = np.genfromtxt(out / "probes.csv", delimiter=",", names=True, deletechars="")
        value = float(np.nanmax(np.abs(d[name])))
    return comm.bcast(value, root=0)


# ## Fig. 15: sweeps of the solar angle, the specific heat and the damping
STUDY = {"solar_angle": [45.0, 65.0, 80.0], "specific_heat": [460.5, 921.0, 1842.0],
         "damping": [1e-4, 1e-3, 1e-2]}


def study(args: argparse.Namespace) -> dict:
    """Run the three parameter sweeps (RFTC) and plot hub.wy for each (Fig. 15); the
    summary lists the status of each run."""
    import copy
    comm = MPI.COMM_WORLD
    curves = {}
    summary = {"scene": "satellite_array/study", "status": "running", "runs": {}}
    io.write_summary(Path(args.out) / "summary.json", summary)
    for name, values in STUDY.items():
        for v in values:
            a = copy.copy(args)
            setattr(a, name, v)
            a.model = "rftc"
            out = Path(args.out) / f"{name}_{v:g}"
            summary["runs"][out.name] = run(a, out)["status"]
            if summary["runs"][out.name] != "completed":
                summary["status"] = f"stopped: run {out.name}: {summary['runs'][out.name]}"
                io.write_summary(Path(args.out) / "summary.json", summary)
                return summary
            if comm.rank == 0:
                d = np.genfromtxt(out / "probes.csv", delimiter=",", names=True,
                                  deletechars="")
                curves.setdefault(name, []).append((v, d["t"], d["hub.wy"]))
    if comm.rank == 0:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
        for ax, (name, cs) in zip(axes, curves.items()):
            for v, t, w in cs:
                ax.plot(t, w, lw=1, label=f"{name} = {v:g}")
            ax.set_ylabel("omega_y (rad/s)")
            ax.legend(fontsize=8)
        axes[-1].set_xlabel("t (s)")
        fig.tight_layout()
        fig.savefig(Path(args.out) / "fig15_study.png", dpi=120)
    summary["status"] = "completed"
    io.write_summary(Path(args.out) / "summary.json", summary)
    return summary


def from_command_line() -> dict:
    """Parse the command line (rftc_fem.cli) and run the scene or the study."""
    p = cli.parser("Satellite with a solar array in sunlight (Sec. 7.1.1-7.1.2)",
                   "satellite_array", t_end=100.0, dt=0.05)
    add_arguments(p)
    p.add_argument("--study", action="store_true", help="the parameter sweeps of Fig. 15")
    args = cli.parse(p, quick=dict(t_end=2.0, nx=8, ny=1, write_every=20))
    if args.study:
        return study(args)
    s = run(args, Path(args.out), picture_times=(args.t_end,) if args.pictures is None
            else args.pictures)
    if MPI.COMM_WORLD.rank == 0:
        print(f"satellite_array ({args.model}): {s['status']}, {s['steps']} steps, "
              f"{s['wall_time_s']:.1f} s, max |Phi| = {s['max_constraint_residual']:.2e}")
    return s


if __name__ == "__main__":
    cli.main(from_command_line)
