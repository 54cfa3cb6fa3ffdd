"""scripts/checks/compare_runs.py: equal histories pass at tol 0, a perturbed one is found."""
import importlib.util
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("compare_runs",
                                              ROOT / "scripts" / "checks" / "compare_runs.py")
compare_runs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare_runs)


def write(base: Path, name: str, t: np.ndarray, w: np.ndarray) -> None:
    d = base / "runs" / name
    d.mkdir(parents=True)
    np.savetxt(d / "probes.csv", np.c_[t, w], delimiter=",", header="t,P.w", comments="")


def test_equal_then_perturbed(tmp_path, capsys):
    t = np.linspace(0.0, 1.0, 11)
    w = np.sin(t)
    for side in ("a", "b"):
        write(tmp_path / side, "run1", t, w)
        write(tmp_path / side, "run2", t, 2 * w)
    assert compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    (tmp_path / "b" / "runs" / "run2" / "probes.csv").unlink()
    (tmp_path / "b" / "runs" / "run2").rmdir()
    w2 = 2 * w
    w2[5] += 1e-9
    write(tmp_path / "b", "run2", t, w2)
    assert compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b"),
                              "--csv", str(tmp_path / "t.csv")]) == 1
    rel = 1e-9 / np.max(np.abs(2 * w))
    row = (tmp_path / "t.csv").read_text().splitlines()[2].split(",")
    assert row[0] == "run2" and row[2] == "P.w"
    assert abs(float(row[1]) - rel) < 1e-3 * rel
    assert compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b"), "--tol", "1e-8"]) == 0
    write(tmp_path / "a", "run3", t, w)
    assert compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b"), "--tol", "1"]) == 1
    assert "only in" in capsys.readouterr().out


def test_two_single_runs_are_compared_with_each_other(tmp_path):
    """Two run directories of any names (e.g. the same command run twice, --out A and B)."""
    t = np.linspace(0.0, 1.0, 11)
    write(tmp_path, "A", t, np.sin(t))
    write(tmp_path, "B", t, np.sin(t))
    a, b = tmp_path / "runs" / "A", tmp_path / "runs" / "B"
    assert compare_runs.main([str(a), str(b), "--tol", "0"]) == 0
    write(tmp_path, "C", t, np.sin(t) + 1e-12)
    assert compare_runs.main([str(a), str(tmp_path / "runs" / "C"), "--tol", "0"]) == 1
