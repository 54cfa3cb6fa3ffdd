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
import copy
from pathlib import Path

from mpi4py import MPI

from rftc_fem import cli, io, options, satellite_scene
from rftc_fem.runner import Plot, Run


def run(args: argparse.Namespace, out: Path, picture_times=()) -> Run:
    """One satellite run with the plots of Figs. 13-14."""
    m, th = args.model.upper(), args.model != "rfc"
    return satellite_scene.run(args, out, "satellite_array", picture_times=picture_times, plots=[
        Plot("deflection_temperature.png", ["P.w"] + ["P.T1"] * th,
             f"Satellite and array, {m} (Fig. 13)", ["w at P (m)"] + ["T1 at P (K/m)"] * th),
        Plot("hub.png", ["hub.vz", "hub.wy"], f"Hub motion, {m} (Fig. 14)",
             ["v_z (m/s)", "omega_y (rad/s)"])])


# ## Fig. 15: sweeps of the solar angle, the specific heat and the damping
STUDY = {"solar_angle": [45.0, 65.0, 80.0], "specific_heat": [460.5, 921.0, 1842.0],
         "damping": [1e-4, 1e-3, 1e-2]}


def study(args: argparse.Namespace) -> dict:
    """Run the three parameter sweeps (RFTC) and plot hub.wy for each (Fig. 15); the
    summary lists the status of each run."""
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
            r = run(a, out)
            summary["runs"][out.name] = r.status
            if summary["runs"][out.name] != "completed":
                summary["status"] = f"stopped: run {out.name}: {summary['runs'][out.name]}"
                io.write_summary(Path(args.out) / "summary.json", summary)
                return summary
            curves.setdefault(name, []).append((v, r.history["t"], r.history["hub.wy"]))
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
    options.add_satellite_arguments(p)
    options.add_membrane_argument(p)
    p.add_argument("--study", action="store_true", help="the parameter sweeps of Fig. 15")
    args = cli.parse(p, quick=dict(t_end=2.0, nx=8, ny=1, write_every=20))
    if args.study:
        return study(args)
    s = run(args, Path(args.out), picture_times=(args.t_end,) if args.pictures is None
            else args.pictures).summary
    if MPI.COMM_WORLD.rank == 0:
        print(f"satellite_array ({args.model}): {s['status']}, {s['steps']} steps, "
              f"{s['wall_time_s']:.1f} s, max |Phi| = {s['max_constraint_residual']:.2e}")
    return s


if __name__ == "__main__":
    cli.main(from_command_line)
