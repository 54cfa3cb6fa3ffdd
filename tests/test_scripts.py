"""Every script runs with --quick, serially and with mpirun -n 2, and keeps its contract."""
import json

import numpy as np
import pytest

from conftest import run_script


@pytest.mark.parametrize("case", ["clamped-plate", "simply-supported-plate", "rigid-motion"])
def test_verification_cases_run(case, tmp_path):
    run_script("checks/verification", case, "--nx", "4", "--ny", "4", "--out", str(tmp_path))
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "completed"
    assert s["scene"] == f"verification/{case}"


def test_unknown_case_is_refused(tmp_path):
    proc = run_script("checks/verification", "no-such-case", "--out", str(tmp_path), check=False)
    assert proc.returncode != 0
    assert "invalid choice" in proc.stderr


def test_bad_parameter_names_the_parameter(tmp_path):
    proc = run_script("checks/verification", "clamped-plate", "--h", "-0.01",
                      "--out", str(tmp_path), check=False)
    assert proc.returncode == 2
    assert "argument --h: must be a finite number > 0, got '-0.01'" in proc.stderr


@pytest.mark.mpi
def test_clamped_plate_serial_and_two_ranks_agree(tmp_path):
    run_script("checks/verification", "clamped-plate", "--out", str(tmp_path / "s"))
    run_script("checks/verification", "clamped-plate", "--out", str(tmp_path / "p"), ranks=2)
    ws, wp = (json.loads((tmp_path / d / "summary.json").read_text())["result"]["w_center"]
              for d in ("s", "p"))
    assert abs(wp / ws - 1.0) < 1e-10


@pytest.mark.mpi
def test_reduced_membrane_rule_meets_the_closed_form_serially_and_on_two_ranks(tmp_path):
    """--membrane reduced on the clamped plate: within --check's 1e-3 of Timoshenko's centre
    deflection (measured 8.1e-5 on 8 x 8), the same on one rank and two."""
    args = ("checks/verification", "clamped-plate", "--membrane", "reduced", "--nx", "8",
            "--ny", "8", "--check")
    run_script(*args, "--out", str(tmp_path / "s"))
    run_script(*args, "--out", str(tmp_path / "p"), ranks=2)
    ss, sp = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("s", "p"))
    assert ss["parameters"]["membrane"] == "reduced"
    assert ss["check"]["value"] < 1e-3
    assert abs(sp["result"]["w_center"] / ss["result"]["w_center"] - 1.0) < 1e-10


@pytest.mark.mpi
def test_vibration_history_serial_and_two_ranks_agree(tmp_path):
    args = ["cantilever-vibration", "--quick", "--no-progress"]
    run_script("checks/verification", *args, "--out", str(tmp_path / "s"))
    run_script("checks/verification", *args, "--out", str(tmp_path / "p"), ranks=2)
    s, p = (np.genfromtxt(tmp_path / d / "probes.csv", delimiter=",", names=True)
            for d in ("s", "p"))
    assert len(s) == len(p) > 50
    scale = np.abs(s["Pw"] if "Pw" in s.dtype.names else s["P.w"]).max()
    for name in s.dtype.names:
        ref = np.abs(s[name]).max()
        assert np.abs(s[name] - p[name]).max() <= 1e-8 * max(ref, scale if name != "t" else 1.0), name


@pytest.mark.parametrize("ranks", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_heavy_cantilever_quick_writes_the_output_contract(tmp_path, ranks):
    run_script("checks/heavy_cantilever", "--quick", "--no-progress", "--out", str(tmp_path),
               ranks=ranks)
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("scene", "status", "dofs", "steps", "rejected_steps", "newton_iterations",
                "wall_time_s", "mpi_ranks"):
        assert key in s, key
    assert s["status"] == "completed"
    assert s["mpi_ranks"] == ranks
    assert (tmp_path / "fields.xdmf").exists() and (tmp_path / "fields" / "mesh.h5").exists()
    assert (tmp_path / "heavy_cantilever.png").stat().st_size > 1000
    header = (tmp_path / "probes.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "P.w" in header
