# # Benchmark: the clamped square plate under uniform pressure (issue 2)
#
# The verification case of paper Sec. 2 (Eqs. 1-17; `scripts/checks/verification.py`,
# `plate_under_pressure`): a clamped a x a plate, pressure q, centre deflection
# w = 0.00126532 q a^4 / D (Timoshenko & Woinowsky-Krieger, Table 35). On n x n meshes from
# about 10^3 to 10^5 DOFs (BFS^3: 12 DOFs per vertex, 12 (n+1)^2) this script measures
#
# - (a) assembly of the residual and of the Jacobian, nonlinear (Eq. 6) and linear model,
# - (b) one Newton iteration from the flat state: residual + Jacobian + LU (MUMPS by
#   default; any `-rftc_ksp_*` / `-rftc_pc_*` option) factorization + solve, split,
# - (c) the one-off cost of form compilation: first run (empty FFCx cache) and cached,
#
# in serial and on 2 MPI ranks (the script starts `mpirun -n 2` itself and merges the
# results), beside scikit-fem's scalar linear BFS plate (`ElementQuadBFS`, 4 DOFs per vertex)
# on the same mesh and on a mesh with the same number of DOFs. Both codes report the centre
# deflection and its ratio to the closed form.
#
# ```
# python scripts/bench/bench_plate.py --quick                 # regression mode, < 2 min
# python scripts/bench/bench_plate.py                          # 10^3 .. 10^5 DOFs
# python scripts/bench/bench_plate.py --sizes 28 90 --ranks 1 --no-skfem \
#     -rftc_pc_factor_mat_solver_type superlu_dist       # another direct solver
# python scripts/bench/bench_plate.py --kernel-study 32        # per-cell kernel cost (FFCx/JIT)
# ```
#
# Writes `DIR/bench_plate.csv`, `DIR/bench_plate.png` (time vs DOFs, log-log) and, with
# `--kernel-study`, `DIR/kernel_study.csv`. Timings: `time.perf_counter` between MPI
# barriers, the slowest rank, the minimum over `--repeat` repetitions (the machine is shared).
# Results and conclusions: `docs/benchmarks.md`.
from __future__ import annotations

import argparse
import csv
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from mpi4py import MPI  # noqa: E402

from forms import plate as plate_forms  # noqa: E402
from forms.plate import PlateMaterial  # noqa: E402
from rftc_fem import cli, compat  # noqa: E402
from rftc_fem.assembly import MonolithicSystem  # noqa: E402
from rftc_fem.newton import NewtonSolver  # noqa: E402
from rftc_fem.plate import Plate, rectangle  # noqa: E402
from rftc_fem.probes import PlateProbes  # noqa: E402
from rftc_fem.script_runs import child_env  # noqa: E402

CLAMPED_SQUARE = 0.00126532  # w D / (q a^4), Timoshenko & Woinowsky-Krieger Table 35
DEFAULT_SIZES = (8, 16, 28, 45, 64, 90)  # 972 ... 99372 DOFs
QUICK_SIZES = (8, 16)
PARAMS = dict(a=1.0, h=0.01, E=1e9, nu=0.3, q=1.0)
COLUMNS = ["code", "model", "ranks", "n", "cells", "dofs", "compile_cold_s", "compile_cached_s",
           "residual_s", "jacobian_s", "factor_first_s", "factor_s", "solve_s", "newton_iter_s",
           "ksp_its", "w_center", "w_ratio", "blas"]


def _material() -> PlateMaterial:
    p = PARAMS
    return PlateMaterial(E=p["E"], nu=p["nu"], rho=1.0, thickness=p["h"])


def _w_ref() -> float:
    return CLAMPED_SQUARE * PARAMS["q"] * PARAMS["a"]**4 / _material().bending_stiffness


def blas_library() -> str:
    """The BLAS shared object this process runs MUMPS with (reference BLAS is slow)."""
    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f
                    if Path(line.split()[-1]).name.startswith(("libblas", "libopenblas"))
                    and "numpy" not in line and "scipy" not in line}
        return ";".join(sorted(Path(p).parent.name + "/" + Path(p).name for p in libs)) or "?"
    except OSError:
        return "?"


# ## Timing
# Every rank runs the callable between barriers; the slowest rank counts; the minimum over
# the repetitions is reported.
def timed(fn, comm: MPI.Comm) -> float:
    comm.Barrier()
    start = time.perf_counter()
    fn()
    comm.Barrier()
    return comm.allreduce(time.perf_counter() - start, op=MPI.MAX)


# ## The DOLFINx plate
# The same problem as `verification.plate_under_pressure`: all of r, r_x, r_y, r_xy held on the
# edges, load q along +z. One Newton iteration from the flat state gives the linear solution
# for both models (no prestress, so no geometric stiffness), hence the centre deflection.
def plate_problem(n: int, linear: bool, comm: MPI.Comm = MPI.COMM_WORLD,
                  form_options: dict | None = None):
    a, q = PARAMS["a"], PARAMS["q"]
    plate = Plate(rectangle(comm, a, a, n, n), _material(), linear=linear)
    edge = lambda x: (np.isclose(x[0], 0.0) | np.isclose(x[0], a) |  # noqa: E731
                      np.isclose(x[1], 0.0) | np.isclose(x[1], a))
    bcs = [plate.fix(plate.vertices_where(edge))]
    dr = ufl.TestFunction(plate.V)
    F = plate.elastic_residual() - fem.Constant(plate.mesh, q) * dr[2] * plate.dx
    return plate, F, bcs


def bench_dolfinx(n: int, linear: bool, repeat: int, comm: MPI.Comm = MPI.COMM_WORLD) -> dict:
    """Assembly, factorization and solve times of one Newton iteration on an n x n mesh."""
    plate, F, bcs = plate_problem(n, linear, comm)
    t0 = time.perf_counter()
    system = MonolithicSystem([plate.r], [F], bcs)
    compile_s = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    newton = NewtonSolver(system)  # its KSP: MUMPS LU unless -rftc_ksp_* / -rftc_pc_* say else
    ksp = newton.snes.getKSP()
    x, b, A = system.x, system.b, system.A
    dx = x.duplicate()
    probe = PlateProbes(plate.mesh, {"C": (0.5 * PARAMS["a"],) * 2},
                        {"w": plate.r[2] - plate.R[2]})
    row = dict(code="dolfinx", model="linear" if linear else "nonlinear", ranks=comm.size, n=n,
               cells=n * n, dofs=system.size, compile_in_run_s=compile_s)
    times = {k: [] for k in ("residual_s", "jacobian_s", "factor_s", "solve_s", "newton_iter_s")}
    for k in range(repeat):
        plate.r.x.array[:] = plate.R.x.array  # start every repetition from the flat state
        system.apply_bcs()
        system.gather(x)
        tr = timed(lambda: system.residual(None, x, b), comm)
        tj = timed(lambda: system.jacobian(None, x, A, A), comm)
        ksp.setOperators(A)  # as SNES does each iteration
        tf = timed(ksp.setUp, comm)  # 1st: symbolic + numeric; then numeric only (as in SNES)
        ts = timed(lambda: ksp.solve(b, dx), comm)
        x.axpy(-1.0, dx)
        system.scatter(x)
        if k == 0:
            row["factor_first_s"] = tf
            row["newton_iter_first_s"] = tr + tj + tf + ts
        for key, t in zip(("residual_s", "jacobian_s", "factor_s", "solve_s"), (tr, tj, tf, ts)):
            times[key].append(t)
        times["newton_iter_s"].append(tr + tj + tf + ts)
    row.update({k: min(v) for k, v in times.items()})
    row["ksp_its"] = ksp.getIterationNumber()
    reason = ksp.getConvergedReason()
    w = probe.values()
    w = comm.bcast(None if w is None else float(w[0]), root=0)
    row["w_center"] = w if reason >= 0 else float("nan")
    row["w_ratio"] = row["w_center"] / _w_ref()
    row["blas"] = blas_library()
    return row


# ## Form compilation, first run and cached
# FFCx caches the compiled kernels in `~/.cache/fenics`. The cold time compiles into an empty
# temporary cache directory; the cached time compiles the same forms again in a new process.
def compile_worker(linear: bool, cache_dir: str) -> float:
    plate, F, _ = plate_problem(4, linear)
    J = ufl.derivative(F, plate.r, ufl.TrialFunction(plate.V))
    start = time.perf_counter()
    compat.form(F, jit={"cache_dir": cache_dir})
    compat.form(J, jit={"cache_dir": cache_dir})
    return time.perf_counter() - start


def compile_costs(linear: bool) -> tuple[float, float, float]:
    """Wall time of compiling residual + Jacobian in three fresh processes sharing one new
    cache directory: (first run, second, third). Seen on 0.5.2: the second process still
    compiles one form anew (its signature differs from the first process's), the third finds
    everything cached; so "cached" is the third."""
    tmp = tempfile.mkdtemp(prefix="bench_plate_ffcx_")
    try:
        out = []
        for _ in range(3):
            cmd = [sys.executable, __file__, "--compile-worker", "linear" if linear else "nonlinear",
                   "--cache-dir", tmp]
            res = subprocess.run(cmd, capture_output=True, text=True, env=_clean_env(), check=True)
            out.append(float(res.stdout.strip().splitlines()[-1]))
        return out[0], out[1], out[2]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# ## scikit-fem: the scalar linear plate
# The same biharmonic form, D inner(hess w, hess w) (equal to the nu-form for a clamped plate),
# 4 x 4 Gauss points as ours, every boundary DOF (w, w_x, w_y, w_xy) held, scipy's default
# sparse solver (`skfem.solve` -> `spsolve`).
def bench_skfem(n: int, repeat: int) -> dict:
    from skfem import (Basis, BilinearForm, ElementQuadBFS, LinearForm, MeshQuad, asm,
                       condense, solve)
    from skfem.helpers import dd, ddot
    D = _material().bending_stiffness
    q = PARAMS["q"]

    @BilinearForm
    def bending(u, v, _):
        return D * ddot(dd(u), dd(v))

    @LinearForm
    def load(v, _):
        return q * v

    comm = MPI.COMM_SELF
    t = {"residual_s": [], "jacobian_s": [], "solve_s": []}
    for _ in range(repeat):
        grid = np.linspace(0.0, PARAMS["a"], n + 1)
        basis = Basis(MeshQuad.init_tensor(grid, grid), ElementQuadBFS(), intorder=6)
        K = f = u = None

        def assemble_K():
            nonlocal K
            K = asm(bending, basis)

        def assemble_f():
            nonlocal f
            f = asm(load, basis)

        def solve_():
            nonlocal u
            u = solve(*condense(K, f, D=basis.get_dofs()))

        t["jacobian_s"].append(timed(assemble_K, comm))
        t["residual_s"].append(timed(assemble_f, comm))
        t["solve_s"].append(timed(solve_, comm))
    w = float((basis.probes(np.array([[0.5 * PARAMS["a"]], [0.5 * PARAMS["a"]]])) @ u)[0])
    row = dict(code="skfem", model="linear-scalar", ranks=1, n=n, cells=n * n, dofs=basis.N,
               **{k: min(v) for k, v in t.items()}, w_center=w, w_ratio=w / _w_ref(),
               blas=blas_library())
    row["newton_iter_s"] = row["residual_s"] + row["jacobian_s"] + row["solve_s"]
    return row


def skfem_equal_dofs(n: int) -> int:
    """Mesh size m with 4 (m+1)^2 ~ 12 (n+1)^2 scalar BFS DOFs."""
    return int(round(np.sqrt(3.0) * (n + 1))) - 1


# ## The per-cell cost of the Jacobian kernel
# Kernel time per cell = assembly time into a BAIJ matrix minus the same assembly with
# FFCx's empty kernels (`tabulate_tensor_void`), over the cells. Variants: C compiler flags
# (`jit_params["cffi_extra_compile_args"]`, DOLFINx default ["-O2", "-g0"]), FFCx parameters,
# the curvature written with n_bar/|n_bar| or |n_bar|^-1 applied after the dot products, and
# the quadrature degree. Also the insertion cost of AIJ (what MonolithicSystem creates) vs BAIJ.
def _curvature_scaled_after(r):
    """kappa = [r_xx.n_bar, r_yy.n_bar, 2 r_xy.n_bar] / |n_bar|: same value as Eq. (6)."""
    H = ufl.grad(ufl.grad(r))
    nb = plate_forms.normal(r)
    inv = 1.0 / ufl.sqrt(ufl.dot(nb, nb))
    return ufl.as_vector([ufl.dot(H[:, 0, 0], nb) * inv, ufl.dot(H[:, 1, 1], nb) * inv,
                          2.0 * ufl.dot(H[:, 0, 1], nb) * inv])


def _linear_strains_flat(u, R):
    """The linear model about the flat reference X -> (x, y, 0) with R_x, R_y, N as literals."""
    ex, ey, ez = (ufl.as_vector(v) for v in ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]))
    gu = ufl.grad(u)
    H = ufl.grad(gu)
    eps0 = ufl.as_vector([ufl.dot(ex, gu[:, 0]), ufl.dot(ey, gu[:, 1]),
                          ufl.dot(ex, gu[:, 1]) + ufl.dot(ey, gu[:, 0])])
    kappa = ufl.as_vector([ufl.dot(H[:, 0, 0], ez), ufl.dot(H[:, 1, 1], ez),
                           2.0 * ufl.dot(H[:, 0, 1], ez)])
    return eps0, kappa


KERNEL_VARIANTS = [
    # name, model, curvature, jit compile args, ffcx params, quadrature degree
    ("baseline -O2 -g0", "nonlinear", None, None, {}, 6),
    ("-O3 -march=native", "nonlinear", None, ["-O3", "-march=native"], {}, 6),
    ("-O2 -ffast-math", "nonlinear", None, ["-O2", "-ffast-math"], {}, 6),
    ("-O3 -march=native -ffast-math", "nonlinear", None,
     ["-O3", "-march=native", "-ffast-math"], {}, 6),
    ("-O2 -march=native -ffast-math", "nonlinear", None,
     ["-O2", "-march=native", "-ffast-math"], {}, 6),
    ("table_rtol=1e-4 table_atol=1e-7", "nonlinear", None, None,
     {"table_rtol": 1e-4, "table_atol": 1e-7}, 6),
    ("padlen=4", "nonlinear", None, None, {"padlen": 4}, 6),
    ("kappa = (H.n_bar)/|n_bar|", "nonlinear", "scaled_after", None, {}, 6),
    ("kappa = (H.n_bar)/|n_bar| -O3 -march=native -ffast-math", "nonlinear", "scaled_after",
     ["-O3", "-march=native", "-ffast-math"], {}, 6),
    ("quadrature degree 4 (3x3 points)", "nonlinear", None, None, {}, 4),
    ("linear, baseline", "linear", None, None, {}, 6),
    ("linear, flat reference as literals", "linear", "flat", None, {}, 6),
    ("linear, flat literals -O3 -march=native -ffast-math", "linear", "flat",
     ["-O3", "-march=native", "-ffast-math"], {}, 6),
]


def kernel_study(n: int, repeat: int, out: Path) -> list[dict]:
    from dolfinx.fem.petsc import assemble_matrix, assemble_vector, create_matrix
    comm = MPI.COMM_WORLD
    rows = []
    norm_ref = {}
    for name, model, variant, cflags, ffcx_params, degree in KERNEL_VARIANTS:
        saved = (plate_forms.curvature, plate_forms.linear_strains)
        if variant == "scaled_after":
            plate_forms.curvature = _curvature_scaled_after
        elif variant == "flat":
            plate_forms.linear_strains = _linear_strains_flat
        try:
            plate = Plate(rectangle(comm, 1.0, 1.0, n, n), _material(),
                          linear=(model == "linear"), quadrature_degree=degree)
            edge = lambda x: (np.isclose(x[0], 0.0) | np.isclose(x[0], 1.0) |  # noqa: E731
                              np.isclose(x[1], 0.0) | np.isclose(x[1], 1.0))
            bcs = [plate.fix(plate.vertices_where(edge))]
            # a curved, stretched state so that the nonlinear kernel is not at its flat point
            from rftc_fem.elements import hermite_interpolate
            hermite_interpolate(plate.r, plate.frame, lambda X: ufl.as_vector(
                [1.01 * X[0], X[1], 0.05 * X[0] * X[1] * (1 - X[0])]))
            F = plate.elastic_residual()
            J = ufl.derivative(F, plate.r, ufl.TrialFunction(plate.V))
            jit = {"cffi_extra_compile_args": cflags} if cflags else {}
            t0 = time.perf_counter()
            Jc = compat.form(J, dict(ffcx_params), jit)
            t_compile = time.perf_counter() - t0
            Fc = compat.form(F, dict(ffcx_params), jit)
            Jv = compat.form(J, {**ffcx_params, "tabulate_tensor_void": True}, jit)
        finally:
            plate_forms.curvature, plate_forms.linear_strains = saved
        cells = n * n

        def t_assemble(form, mat_type):
            A = create_matrix(form, mat_type) if mat_type else create_matrix(form)

            def go():
                A.zeroEntries()
                assemble_matrix(A, form, bcs=bcs)
                A.assemble()
            t = min(timed(go, comm) for _ in range(repeat))
            return t, A

        tb, A = t_assemble(Jc, "baij")
        tv, _ = t_assemble(Jv, "baij")
        ta, _ = t_assemble(Jc, None)
        tav, _ = t_assemble(Jv, None)
        b = assemble_vector(Fc)

        def res():
            with b.localForm() as bl:
                bl.set(0.0)
            assemble_vector(b, Fc)
        tr = min(timed(res, comm) for _ in range(repeat))
        norm = A.norm()
        norm_ref.setdefault(model, norm)
        rows.append({"variant": name, "model": model, "n": n, "compile_s": t_compile,
                     "jacobian_kernel_us_per_cell": (tb - tv) / cells * 1e6,
                     "jacobian_baij_us_per_cell": tb / cells * 1e6,
                     "jacobian_aij_us_per_cell": ta / cells * 1e6,
                     "insert_aij_us_per_cell": tav / cells * 1e6,
                     "insert_baij_us_per_cell": tv / cells * 1e6,
                     "residual_us_per_cell": tr / cells * 1e6,
                     "jacobian_norm_rel_change": abs(norm - norm_ref[model]) / norm_ref[model]})
        if comm.rank == 0:
            r = rows[-1]
            print(f"{name:58s} kernel {r['jacobian_kernel_us_per_cell']:6.1f} us/cell  "
                  f"(AIJ total {r['jacobian_aij_us_per_cell']:6.1f}, BAIJ total "
                  f"{r['jacobian_baij_us_per_cell']:6.1f}, insert AIJ "
                  f"{r['insert_aij_us_per_cell']:5.1f} / BAIJ {r['insert_baij_us_per_cell']:4.1f})"
                  f"  residual {r['residual_us_per_cell']:5.2f}  |J| rel.change "
                  f"{r['jacobian_norm_rel_change']:.1e}  compile {t_compile:5.1f} s", flush=True)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "kernel_study.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return rows


# ## Driver: serial in this process, 2 ranks in a subprocess, merged
def _clean_env() -> dict:
    """Environment for a child mpirun/python: without this singleton's OpenMPI/PMIx state,
    allowed to run as root."""
    return child_env(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def run_dolfinx(sizes, repeat, models) -> list[dict]:
    rows = []
    for n in sizes:
        for model in models:
            rows.append(bench_dolfinx(n, model == "linear", repeat))
            if MPI.COMM_WORLD.rank == 0:
                _print_rows(rows[-1:], header=len(rows) == 1)
    return rows


def run_mpi(ranks: int, sizes, repeat, models, petsc_args, tmp: Path) -> list[dict]:
    path = tmp / f"ranks{ranks}.json"
    cmd = ["mpirun", "-n", str(ranks), sys.executable, "-m", "mpi4py", __file__, "--worker",
           str(path), "--repeat", str(repeat), "--models", *models, "--sizes",
           *map(str, sizes), *petsc_args]
    subprocess.run(cmd, env=_clean_env(), check=True)
    return json.loads(path.read_text())


def _fmt(v, spec=".3g"):
    if v is None or v == "":
        return "-"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


def _print_rows(rows, header=True):
    cols = [("code", 7), ("model", 13), ("ranks", 5), ("n", 4), ("dofs", 7),
            ("residual_s", 10), ("jacobian_s", 10), ("factor_first_s", 12), ("factor_s", 9),
            ("solve_s", 8), ("newton_iter_s", 13), ("ksp_its", 7), ("w_ratio", 10)]
    if header:
        print("  ".join(f"{c:>{w}s}" for c, w in cols))
    for r in rows:
        print("  ".join(f"{_fmt(r.get(c), '.7f' if c == 'w_ratio' else '.3g'):>{w}s}"
                        for c, w in cols), flush=True)


def write_csv(rows: list[dict], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    extra = sorted({k for r in rows for k in r} - set(COLUMNS))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS + extra)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in COLUMNS + extra})


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    series = [("dolfinx", "nonlinear", "jacobian_s", "o-", "Jacobian assembly, nonlinear"),
              ("dolfinx", "linear", "jacobian_s", "s-", "Jacobian assembly, linear"),
              ("dolfinx", "nonlinear", "newton_iter_s", "o--", "Newton iteration, nonlinear"),
              ("dolfinx", "linear", "newton_iter_s", "s--", "Newton iteration, linear"),
              ("skfem", "linear-scalar", "jacobian_s", "^-", "skfem assembly (scalar linear)"),
              ("skfem", "linear-scalar", "newton_iter_s", "^--", "skfem assembly + solve")]
    for ranks in sorted({r["ranks"] for r in rows}):
        for code, model, key, style, label in series:
            pts = sorted((r["dofs"], r[key]) for r in rows if r["code"] == code and
                         r["model"] == model and r["ranks"] == ranks and r.get(key))
            if pts:
                d, t = zip(*pts)
                ax.loglog(d, t, style, label=f"{label}, {ranks} rank{'s' if ranks > 1 else ''}",
                          alpha=1.0 if ranks == 1 else 0.6)
    ax.set_xlabel("DOFs")
    ax.set_ylabel("wall time (s)")
    ax.set_title("Clamped plate under pressure: DOLFINx BFS$^3$ plate vs scikit-fem BFS")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(sizes=DEFAULT_SIZES, repeat: int = 3, out: Path = Path("results/bench_plate"),
         ranks=(1, 2), models=("nonlinear", "linear"), skfem: bool = True,
         compile_costs_: bool = True, petsc_args=()) -> list[dict]:
    out = Path(out)
    rows = []
    compile_s = {}
    if compile_costs_:
        for model in models:
            compile_s[model] = compile_costs(model == "linear")
            print(f"form compilation ({model}, residual + Jacobian): first run "
                  f"{compile_s[model][0]:.2f} s, 2nd process {compile_s[model][1]:.2f} s, "
                  f"cached (3rd) {compile_s[model][2]:.3f} s", flush=True)
    if 1 in ranks:
        rows += run_dolfinx(sizes, repeat, models)
    with tempfile.TemporaryDirectory(prefix="bench_plate_") as tmp:
        for nr in ranks:
            if nr > 1:
                rows += run_mpi(nr, sizes, repeat, models, list(petsc_args), Path(tmp))
    for r in rows:
        if r["model"] in compile_s:
            r["compile_cold_s"], r["compile_second_s"], r["compile_cached_s"] = \
                compile_s[r["model"]]
            r["compile_in_run_s"] = r.pop("compile_in_run_s", None)
    if skfem:
        for n in sizes:
            for m in sorted({n, skfem_equal_dofs(n)}):
                if any(r["code"] == "skfem" and r["n"] == m for r in rows):
                    continue
                rows.append(bench_skfem(m, repeat))
    rows.sort(key=lambda r: (r["dofs"] if r["code"] == "dolfinx" else 4 * r["n"] ** 2,
                             r["code"], r["model"], r["ranks"]))
    print(f"\nBLAS: {blas_library()}; times in s (min of {repeat}); w_ratio = w_centre / "
          f"({CLAMPED_SQUARE} q a^4 / D)")
    _print_rows(sorted(rows, key=lambda r: (r["n"], r["code"], r["model"], r["ranks"])))
    _print_speedups(rows)
    write_csv(rows, out / "bench_plate.csv")
    plot(rows, out / "bench_plate.png")
    print(f"wrote {out / 'bench_plate.csv'} and {out / 'bench_plate.png'}")
    return rows


def _print_speedups(rows: list[dict]) -> None:
    """skfem time / our time at the largest mesh: equal mesh and equal DOFs."""
    ours = [r for r in rows if r["code"] == "dolfinx"]
    sk = {r["n"]: r for r in rows if r["code"] == "skfem"}
    if not ours or not sk:
        return
    n = max(r["n"] for r in ours)
    print(f"\nskfem / dolfinx time (>1: dolfinx faster), n = {n} "
          f"(dolfinx {12 * (n + 1) ** 2} DOFs):")
    for r in sorted(ours, key=lambda r: (r["model"], r["ranks"])):
        if r["n"] != n:
            continue
        for label, m in (("same mesh", n), ("same DOFs", skfem_equal_dofs(n))):
            s = sk.get(m)
            if s:
                print(f"  {r['model']:9s} {r['ranks']} rank(s) vs skfem {label} "
                      f"({s['dofs']} DOFs): assembly {s['jacobian_s'] / r['jacobian_s']:.2f}x, "
                      f"assembly + solve {s['newton_iter_s'] / r['newton_iter_s']:.2f}x")


def from_command_line() -> None:
    """Parse the command line (rftc_fem.cli) and run the benchmark or one of its workers."""
    p = cli.parser("Clamped-plate benchmark: DOLFINx ANCF plate vs scikit-fem (issue 2)",
                   "bench_plate", run_directory=False)
    p.add_argument("--sizes", type=int, nargs="+", default=None,
                   help=f"n of the n x n meshes (default {list(DEFAULT_SIZES)}, --quick "
                        f"{list(QUICK_SIZES)})")
    p.add_argument("--repeat", type=int, default=3, help="repetitions (minimum reported)")
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2], help="MPI rank counts")
    p.add_argument("--models", nargs="+", default=["nonlinear", "linear"],
                   choices=["nonlinear", "linear"])
    p.add_argument("--no-skfem", action="store_true", help="skip scikit-fem")
    p.add_argument("--no-compile", action="store_true", help="skip the compile-cost runs")
    p.add_argument("--kernel-study", type=int, metavar="N", default=None,
                   help="only the per-cell Jacobian kernel study on an N x N mesh")
    p.add_argument("--worker", type=Path, default=None, help=argparse.SUPPRESS)
    p.add_argument("--compile-worker", choices=["linear", "nonlinear"], default=None,
                   help=argparse.SUPPRESS)
    p.add_argument("--cache-dir", default=None, help=argparse.SUPPRESS)
    argv = sys.argv[1:]
    args, petsc_args = p.parse_known_args(argv)
    args = cli.parse(p, argv)  # inserts the PETSc options
    if args.compile_worker:
        print(compile_worker(args.compile_worker == "linear", args.cache_dir))
        sys.exit(0)
    sizes = args.sizes or (QUICK_SIZES if args.quick else DEFAULT_SIZES)
    repeat = 2 if args.quick and args.repeat == 3 else args.repeat
    if args.worker is not None:
        rows = run_dolfinx(sizes, repeat, args.models)
        if MPI.COMM_WORLD.rank == 0:
            args.worker.write_text(json.dumps(rows))
        sys.exit(0)
    if args.kernel_study is not None:
        kernel_study(args.kernel_study, repeat, args.out)
        sys.exit(0)
    if MPI.COMM_WORLD.size > 1:
        sys.exit("run bench_plate.py in serial: it starts its own `mpirun -n 2` workers")
    main(sizes, repeat, args.out, tuple(args.ranks), tuple(args.models), not args.no_skfem,
         not args.no_compile, petsc_args)


if __name__ == "__main__":
    cli.main(from_command_line)
