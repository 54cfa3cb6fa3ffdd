"""What a run tells you (README): exit status, one-line refusals, the run directory, summary.json.

Rejected input must be refused before any form is compiled, so most of these runs take about a
second; the few that run a scene use the smallest one.
"""
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from petsc4py import PETSc

from conftest import MPIRUN_VARS, ROOT, SCRIPTS

from rftc_fem import cli, io
from rftc_fem.script_runs import child_env

ENV = child_env(**MPIRUN_VARS)


def run_script(name, *args, ranks=1, timeout=600.0, check=True):
    """scripts/<name>.py (``name`` relative to scripts/) as a user starts it: ``python``
    (not ``-m mpi4py``, whose own abort on a non-zero exit would add MPI's banner to the one
    line), under mpirun for ranks > 1."""
    cmd = [sys.executable, str(SCRIPTS / f"{name}.py"), *args]
    if ranks > 1:
        cmd = ["mpirun", "-n", str(ranks), *cmd]
    proc = subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True,
                          timeout=timeout)
    if check and proc.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def _strict_json(path):
    """summary.json parsed by a reader that refuses NaN/Infinity (they are not JSON)."""
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(path.read_text(), parse_constant=refuse)


def _refused(script, *args, out):
    """Run with input that must be refused: exit 2, one line on stderr, no traceback, no
    output directory; returns that line."""
    start = time.perf_counter()
    proc = run_script(script, *args, "--no-progress", "--out", str(out), check=False,
                      timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == cli.EXIT_USAGE, (proc.returncode, proc.stderr)
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()
    # refused before any form is compiled (a compile alone takes several seconds)
    assert time.perf_counter() - start < 30.0
    return lines[0]


# ## Bad values: the option as typed, in the user's units
@pytest.mark.parametrize("script, args, expect", [
    ("satellite_array", ["--E", "inf"], "--E"),                    # was ~100 lines of gcc errors
    ("satellite_array", ["--E", "-1e9"], "--E"),
    ("satellite_array", ["--nu", "0.5"], "--nu"),
    ("satellite_array", ["--thickness", "0"], "--thickness"),
    ("satellite_array", ["--rho", "-36.8"], "--rho"),
    ("satellite_array", ["--specific-heat", "nan"], "--specific-heat"),
    ("satellite_array", ["--conductivity", "-1"], "--conductivity"),
    ("satellite_array", ["--emissivity", "1.5"], "--emissivity"),   # not emissivity_top
    ("satellite_array", ["--absorptivity", "-0.1"], "--absorptivity"),
    ("satellite_array", ["--solar-angle", "nan"], "--solar-angle"),
    ("satellite_array", ["--write-every", "0"], "--write-every"),   # was ZeroDivisionError
    ("satellite_array", ["--nx", "0"], "--nx"),
    ("satellite_array", ["--dt", "-1"], "--dt"),                    # was finished-looking PNGs
    ("satellite_array", ["--tol", "0"], "--tol"),
    ("satellite_array", ["--tol-temperature", "1e-3"], "--tol-temperature"),  # needs --tol
    ("deploy_array", ["--tol", "1e-4", "--tol-temperature", "-1"], "--tol-temperature"),
    ("satellite_array", ["--t-end", "inf"], "--t-end"),
    ("satellite_array", ["--dt", "0.5", "--t-end", "0.1"], "--dt"),
    ("deploy_array", ["--theta0", "200"], "'200'"),                 # degrees, as typed
    ("deploy_array", ["--shadow-change", "0"], "--shadow-change"),
    ("clamped_plate_thermal", ["--emissivity-top", "2"], "--emissivity-top"),
    ("cantilever_thermal", ["--ny", "1.5"], "--ny"),
    ("checks/verification", ["clamped-plate", "--h", "-0.01"], "--h"),
    ("checks/verification", ["clamped-plate", "--turns", "1"], "--turns"),  # not this case's
    # was ZeroDivisionError:
    ("checks/verification", ["cantilever-moment", "--turns", "0"], "--turns"),
    ("cantilever_thermal", ["-rftc_predictor", "taylor"], "-rftc_predictor"),
    ("cantilever_thermal", ["-rftc_jacobian_reuse", "always"], "-rftc_jacobian_reuse"),
])
def test_bad_value_is_one_line_naming_the_option(tmp_path, script, args, expect):
    line = _refused(script, *args, out=tmp_path / "out")
    assert expect in line, line


# ## Unknown arguments are refused, not handed to PETSc or dropped
@pytest.mark.parametrize("args, expect", [
    (["-dt", "0.5"], "-dt (did you mean --dt?)"),
    (["stray"], "'stray'"),
    (["--no-such-flag"], "--no-such-flag"),
    (["-snes_monitor"], "-snes_monitor"),            # no solver prefix
    (["--thick", "0.02"], "--thick"),                 # no abbreviations
])
def test_unknown_argument_is_refused(tmp_path, args, expect):
    line = _refused("checks/heavy_cantilever", *args, out=tmp_path / "out")
    assert expect in line, line


# stability_matrix.py drives child processes with its own argparse (usage + error, exit 2)
@pytest.mark.parametrize("script", sorted(p.relative_to(SCRIPTS).with_suffix("").as_posix()
                                          for p in SCRIPTS.glob("**/*.py")
                                          if p.stem != "stability_matrix"))
def test_every_script_refuses_a_stray_word(tmp_path, script):
    positional = {"checks/verification": ["rigid-motion"], "checks/compare_runs": ["A", "B"],
                  "bench/bench_commits": ["c171333", "HEAD"]}
    line = _refused(script, *positional.get(script, []), "stray", out=tmp_path / "out")
    assert line == f"{Path(script).name}.py: error: unrecognized argument 'stray'"


def test_traceback_on_request(tmp_path):
    proc = run_script("satellite_array", "--E", "inf", "--traceback", "--out",
                      str(tmp_path / "out"), check=False)
    assert proc.returncode == cli.EXIT_USAGE
    assert "Traceback" in proc.stderr and "--E" in proc.stderr.strip().splitlines()[-1]


def test_value_checks():
    for check, good, bad in [(cli.positive, ["1e-3", "7"], ["0", "-1", "inf", "nan", "x"]),
                             (cli.nonnegative, ["0", "2"], ["-1e-9", "-inf"]),
                             (cli.unit_interval, ["0", "1", "0.5"], ["1.0001", "-0.1", "nan"]),
                             (cli.poisson_ratio, ["-0.99", "0", "0.49"], ["0.5", "-1", "1"]),
                             (cli.count, ["1", "40"], ["0", "-2", "1.5"]),
                             (cli.finite, ["-1e300", "0"], ["inf", "-inf", "nan"])]:
        for text in good:
            assert check(text) == float(text)
        for text in bad:
            with pytest.raises(Exception) as err:
                check(text)
            assert repr(text) in str(err.value)


def test_petsc_arguments_and_their_use(monkeypatch):
    """Values (also negative numbers) stay with their option; an option SNES read counts as
    used (its value is in effect), a misspelt one does not."""
    monkeypatch.setattr(cli, "_given_petsc", [])
    p = cli.parser("test", "test", run_directory=False)
    args = ["-rftc_t_snes_max_it", "7", "-rftc_t_snes_divergence_tolerance", "-1",
            "-rftc_t_snes_maxit", "3", "-options_left", "0"]
    assert cli._petsc_arguments(p, args) == args
    opts = PETSc.Options()
    opts.insertString(" ".join(args[:6]))
    try:
        snes = PETSc.SNES().create(PETSc.COMM_SELF)
        snes.setOptionsPrefix("rftc_t_")
        snes.setFromOptions()
        assert snes.getTolerances()[3] == 7
        assert cli.unused_petsc_options() == ["-rftc_t_snes_maxit"]
        snes.destroy()
    finally:
        for name in ("rftc_t_snes_max_it", "rftc_t_snes_divergence_tolerance",
                     "rftc_t_snes_maxit"):
            opts.delValue(name)


def test_overwrite_never_clears_the_working_directory(tmp_path, monkeypatch):
    (tmp_path / "summary.json").write_text("{}")
    monkeypatch.chdir(tmp_path)
    assert "working directory" in cli._claim(tmp_path, overwrite=True)
    assert (tmp_path / "summary.json").exists()


# ## The run directory
def test_out_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("mine")
    proc = run_script("checks/heavy_cantilever", "--out", str(f), check=False)
    assert proc.returncode == cli.EXIT_USAGE
    assert proc.stderr.strip().splitlines() == [
        f"heavy_cantilever.py: error: --out {f}: exists and is not a directory"]
    assert f.read_text() == "mine"


def test_non_empty_out_needs_overwrite_and_must_be_a_run(tmp_path):
    out = tmp_path / "home"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    for extra in ([], ["--overwrite"]):
        proc = run_script("checks/heavy_cantilever", "--out", str(out), *extra, check=False)
        assert proc.returncode == cli.EXIT_USAGE, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "--overwrite" in run_script("checks/heavy_cantilever", "--out", str(out),
                                       check=False).stderr
    assert (out / "thesis.tex").read_text() == "precious"


def test_overwrite_clears_an_earlier_run(tmp_path):
    out = tmp_path / "run"
    run_script("checks/verification", "rigid-motion", "--out", str(out))
    (out / "contact.png").write_text("stale plot of an earlier run")
    (out / "sub").mkdir()
    proc = run_script("checks/verification", "rigid-motion", "--out", str(out), check=False)
    assert proc.returncode == cli.EXIT_USAGE and (out / "contact.png").exists()
    run_script("checks/verification", "rigid-motion", "--out", str(out), "--overwrite")
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert _strict_json(out / "summary.json")["status"] == "completed"


# ## Exit status of runs that ran
def test_check_passes_and_fails_against_the_closed_form(tmp_path):
    """clamped-plate 4 x 4: |w/w_TW - 1| = 3.6e-4 (Timoshenko's Table 35) is inside the
    default 1e-3 and outside 1e-5; the printed number is the summary's."""
    ok = run_script("checks/verification", "clamped-plate", "--nx", "4", "--ny", "4", "--check",
                    "--out", str(tmp_path / "a"))
    assert "check passed" in ok.stdout
    proc = run_script("checks/verification", "clamped-plate", "--nx", "4", "--ny", "4", "--check",
                      "--check-tol", "1e-5", "--out", str(tmp_path / "b"), check=False)
    assert proc.returncode == cli.EXIT_CHECK, proc.stderr
    s = _strict_json(tmp_path / "b" / "summary.json")
    err = abs(s["result"]["w_center"] / s["reference"]["w_center"] - 1.0)
    assert s["check"]["value"] == pytest.approx(err, rel=1e-12)
    assert 1e-5 < err < 1e-3
    assert f"{err:.3e}" in proc.stderr and "1.000e-05" in proc.stderr


def test_failed_solve_exits_3(tmp_path):
    """No Newton iteration allowed: every load step and all its bisections fail."""
    proc = run_script("checks/verification", "clamped-plate", "--nx", "2", "--ny", "2", "--out",
                      str(tmp_path), "-rftc_snes_max_it", "0", check=False)
    assert proc.returncode == cli.EXIT_SOLVE, proc.stderr
    assert _strict_json(tmp_path / "summary.json")["status"].startswith("stopped: ")


def test_unused_petsc_option_is_named_after_the_first_step(tmp_path):
    proc = run_script("checks/heavy_cantilever", "--quick", "--no-progress", "--out", str(tmp_path),
                      "-rftc_snes_maxit", "3", "-rftc_snes_max_it", "30", "-options_left",
                      "0", check=False)
    assert proc.returncode == cli.EXIT_USAGE, proc.stderr
    assert proc.stderr.strip().splitlines()[-1].endswith(": -rftc_snes_maxit")
    s = _strict_json(tmp_path / "summary.json")
    assert s["steps"] == 1 and s["status"].startswith("stopped: ")


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_interrupt(tmp_path, sig, code):
    """A signal mid-run: exit 128 + signal, summary.json says "running" while running and
    "stopped: interrupted ..." after, and is strict JSON both times."""
    cmd = [sys.executable, str(SCRIPTS / "checks" / "heavy_cantilever.py"), "--quick",
           "--t-end", "400", "--no-progress", "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:
            csv = tmp_path / "probes.csv"
            if csv.exists() and len(csv.read_text().splitlines()) > 3:
                break
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.2)
        assert _strict_json(tmp_path / "summary.json")["status"] == "running"
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == code, err
    status = _strict_json(tmp_path / "summary.json")["status"]
    assert status.startswith("stopped: interrupted at t=") and status.endswith(sig.name)


# ## MPI: an error on one rank ends every rank
@pytest.mark.mpi
def test_out_is_a_file_under_mpirun(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("mine")
    start = time.perf_counter()
    proc = run_script("checks/heavy_cantilever", "--out", str(f), ranks=2, check=False, timeout=120)
    assert proc.returncode != 0
    assert "not a directory" in proc.stderr
    assert time.perf_counter() - start < 60.0


@pytest.mark.mpi
def test_exception_on_one_rank_aborts_all(tmp_path):
    """Rank 1 raises while rank 0 waits in a collective: both end, with rank 1's message."""
    script = tmp_path / "one_rank_fails.py"
    script.write_text(
        "from mpi4py import MPI\nfrom rftc_fem import cli\n\n"
        "def body():\n"
        "    if MPI.COMM_WORLD.rank == 1:\n"
        "        raise OSError('disk of rank 1 is full')\n"
        "    MPI.COMM_WORLD.barrier()\n\n"
        "cli.main(body)\n")
    start = time.perf_counter()
    proc = subprocess.run(["mpirun", "-n", "2", sys.executable, str(script)], cwd=ROOT,
                          env=ENV, capture_output=True, text=True, timeout=120)
    assert proc.returncode == cli.EXIT_ERROR, (proc.returncode, proc.stderr)
    assert "(rank 1): error: OSError: disk of rank 1 is full" in proc.stderr
    assert time.perf_counter() - start < 60.0


# ## summary.json and plots
def test_summary_is_strict_json_written_atomically(tmp_path):
    path = tmp_path / "summary.json"
    io.write_summary(path, {"status": "completed", "x": math.nan, "y": [math.inf, 1.5],
                            "z": np.float64(-np.inf), "n": np.int64(3), "a": np.ones(2),
                            "p": tmp_path})
    s = _strict_json(path)
    assert s == {"status": "completed", "x": None, "y": [None, 1.5], "z": None, "n": 3,
                 "a": [1.0, 1.0], "p": str(tmp_path)}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]  # no temporary left


def test_plot_of_a_stopped_run_says_so(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt
    history = {"t": np.array([0.0, 0.1]), "P.w": np.array([0.0, 1.0])}
    figures = []
    monkeypatch.setattr(plt, "close", figures.append)
    io.plot_probes(history, tmp_path / "a.png", ["P.w"], "Plate")
    io.plot_probes(history, tmp_path / "b.png", ["P.w"], "Plate", stopped_at=0.1)
    titles = [f.axes[0].get_title() for f in figures]
    assert titles == ["Plate", "Plate (stopped at t = 0.1 s)"]


def test_quick_leaves_an_option_given_on_the_command_line_even_at_its_default(tmp_path):
    """--quick replaces the options not given; one given, also at its default value (--nx 16,
    --t-end=10), stays as given."""
    p = cli.parser("quick values", "quick_test", t_end=10.0, dt=0.1)
    p.add_argument("--nx", type=cli.count, default=16)
    quick = dict(nx=8, t_end=1.0)

    def parse(*argv):
        return cli.parse(p, [*argv, "--out", str(tmp_path / str(len(list(tmp_path.iterdir()))))],
                         quick=quick)

    a = parse("--quick")
    assert (a.nx, a.t_end) == (8, 1.0)
    a = parse("--quick", "--nx", "16")
    assert (a.nx, a.t_end) == (16, 1.0)
    a = parse("--quick", "--t-end=10", "--nx", "4")
    assert (a.nx, a.t_end) == (4, 10.0)
    a = parse("--nx", "16")
    assert (a.nx, a.t_end) == (16, 10.0)
