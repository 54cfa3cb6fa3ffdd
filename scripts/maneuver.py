# # A maneuvering satellite with a solar array in sunlight (paper Sec. 7.1.3; Figs. 16-19)
#
# The satellite of Sec. 7.1 (rftc_fem/satellite_scene.py, Table 1) is held at x_c = y_c =
# z_c = 0 with omega_x = omega_z = 0 and driven about y_c by omega_y(t) of Eq. (54):
# a smooth ramp to omega_s = pi/50 rad/s over t_s = t_b/8, constant, a ramp down to rest at
# t_b = 200 s. The hub's coordinates are prescribed (Cardan angles (0, beta(t), 0) with
# beta = int omega_y dt in closed form): the array follows through the clamp's multipliers,
# undergoing large overall motion while the sunlight s = [sin a0, 0, -cos a0] sweeps over
# both of its faces (both absorb alpha_m = 0.79 and emit zeta = 0.7). After t_b the applied
# angular velocity is released, as in the paper: the hub turns freely about y_c, driven by
# the array's vibration through the clamp, and is still held in x_c, y_c, z_c, omega_x,
# omega_z (`--after-t-b hold` keeps it at rest instead).
#
# `--model rftc|rfct|rfc` compares the complete coupling (incidence from the deformed,
# rotating normal), constant incidence and no thermal effects (Figs. 18-19).
#
# ```
# python scripts/maneuver.py --model rftc
# mpirun -n 2 python scripts/maneuver.py --quick --model rfc
# ```
#
# Probes: P.w (deflection of the free corner in z_c, Eq. 53), P.T1, hub.wy (follows Eq. 54),
# hub.theta_y; plots: omega_y (Fig. 16), w and T1 (Fig. 18), the phase diagram w-dw/dt
# (Fig. 19); fields.xdmf with von Mises stress (Fig. 17).
from __future__ import annotations

from pathlib import Path

import numpy as np
from mpi4py import MPI

from rftc_fem import cli, options, satellite_scene
from rftc_fem.runner import Plot
from rftc_fem.spacecraft import maneuver_angle, maneuver_rate


def phase_diagram(history: dict[str, np.ndarray], out: Path, model: str) -> None:
    """Fig. 19: dw/dt against w at P."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t, w = history["t"], history["P.w"]
    wd = np.gradient(w, t)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.plot(w, wd, lw=0.6)
    ax.set_xlabel("w at P (m)")
    ax.set_ylabel("dw/dt at P (m/s)")
    ax.set_title(f"Phase diagram of P, {model.upper()} (Fig. 19)")
    fig.tight_layout()
    fig.savefig(out / "phase.png", dpi=120)
    plt.close(fig)


def from_command_line() -> dict:
    """Parse the command line (rftc_fem.cli) and run the maneuver."""
    p = cli.parser("Maneuvering satellite with a solar array (Sec. 7.1.3)", "maneuver",
                   t_end=300.0, dt=0.05)
    options.add_satellite_arguments(p)
    options.add_membrane_argument(p)
    p.add_argument("--t-b", type=cli.positive, default=200.0, help="end of the maneuver (s)")
    p.add_argument("--omega-s", type=cli.finite, default=np.pi / 50.0, help="omega_s (rad/s)")
    p.add_argument("--t-s", type=cli.positive, default=None,
                   help="ramp time t_s of Eq. (54) (s; default t_b/8)")
    p.add_argument("--after-t-b", choices=("release", "hold"), default="release",
                   help="after t_b the hub turns freely about y_c (release, the paper's) or "
                        "stays at rest (hold)")

    def ramps_fit(a) -> None:
        if a.t_s is not None and not 2 * a.t_s <= a.t_b:
            raise cli.UsageError(f"argument --t-s: the two ramps of Eq. (54) must fit in "
                                 f"--t-b ({a.t_b:g} s), got {a.t_s:g} s")

    args = cli.parse(p, quick=dict(t_end=4.0, nx=8, ny=1, write_every=20, t_b=16.0),
                     check=ramps_fit)
    t_b, w_s = args.t_b, args.omega_s
    t_s = t_b / 8.0 if args.t_s is None else args.t_s

    def motion(t: float):
        return np.zeros(3), np.array([0.0, maneuver_angle(t, t_b, t_s, omega_s=w_s), 0.0])

    def omega_error(d: dict[str, np.ndarray]) -> dict:
        """|omega_y - Eq. (54)| while the rotation is prescribed."""
        held = d["t"] <= (t_b if args.after_t_b == "release" else np.inf)
        ref = np.array([maneuver_rate(t, t_b, t_s, omega_s=w_s) for t in d["t"][held]])
        err = np.abs(d["hub.wy"][held] - ref)[1:]
        return {"omega_y_max_error": float(err.max(initial=0.0))}

    out = Path(args.out)
    th = ["P.T1"] if args.model != "rfc" else []
    run = satellite_scene.run(args, out, "maneuver", prescribed_motion=motion,
                              release_at=t_b if args.after_t_b == "release" else None, plots=[
        Plot("omega_y.png", ["hub.wy"], "omega_y, prescribed to t_b (Fig. 16)",
             ["omega_y (rad/s)"]),
        Plot("deflection_temperature.png", ["P.w", *th],
             f"Maneuver, {args.model.upper()} (Fig. 18)", ["w at P (m)", *["T1 (K/m)"] * len(th)])],
        picture_times=[t_b * k / 8 for k in range(1, 9)] if args.pictures is None
        else args.pictures, extra=omega_error)  # Fig. 17
    summary = run.summary
    if MPI.COMM_WORLD.rank == 0:
        phase_diagram(run.history, out, args.model)
        print(f"maneuver ({args.model}): {summary['status']}, {summary['steps']} steps, "
              f"{summary['wall_time_s']:.1f} s, |omega_y - Eq. 54| <= "
              f"{summary['omega_y_max_error']:.2e} rad/s")
    return summary


if __name__ == "__main__":
    cli.main(from_command_line)
