# The paper pipeline (scripts/paper.py): its schedule, its reuse of unchanged runs, and that
# every figure and claim names runs that exist. The pipeline itself runs in CI as
# `make paper-quick`, which fails unless every figure is drawn and every claim evaluated.
from __future__ import annotations

import json

import pytest

from conftest import load_script, run_script


@pytest.fixture(scope="module")
def paper():
    return load_script("paper")


@pytest.mark.serial
def test_every_figure_and_claim_names_existing_runs(paper):
    runs = set(paper.RUNS)
    for f in paper.FIGURES:
        assert {c.run for _, cs in f.panels for c in cs} | {r for r, _ in f.pictures} <= runs, f.name
    ids = [c.id for c in paper.CLAIMS]
    assert len(ids) == len(set(ids))
    assert all(c.words and c.quantity and c.where for c in paper.CLAIMS)


@pytest.mark.serial
def test_full_runs_draw_only_the_pictures_the_figures_show(paper):
    # the drawing scripts are those with --pictures; a full run asks for the figures' times
    scripts = {r.script for r in paper.RUNS.values()}
    for script in scripts:
        helptext = run_script(script, "--help").stdout
        assert ("--pictures" in helptext) == (script in paper.DRAWING_SCRIPTS), script
    shown = {}
    for fig in paper.FIGURES:
        for r, t in fig.pictures:
            shown.setdefault(r, set()).add(t)
    assert shown["s72_basic"] == {30.0, 60.0, 90.0, 120.0, 200.0}        # Figs. 21 and 23
    for name, run in paper.RUNS.items():
        args = paper.arguments(name, run, quick=False)
        if run.script in paper.DRAWING_SCRIPTS:
            k = args.index("--pictures")
            assert sorted(float(a) for a in args[k + 1:]) == sorted(shown.get(name, ())), name
        else:
            assert "--pictures" not in args
        # a quick run: the run's arguments without the full length, then its quick ones
        quick = paper.arguments(name, run, quick=True)
        k = quick.index("--quick")
        assert "--t-end" not in quick[:k] and quick[k + 1:] == list(run.quick), name
        assert len(quick[:k]) == len(run.args) - 2 * run.args.count("--t-end"), name


@pytest.mark.serial
def test_schedule_longest_first_balanced(paper):
    names = list(paper.RUNS)
    plan = paper.schedule(names, 3)
    assert sorted(n for ns in plan for n in ns) == sorted(names)      # each run once
    assert plan == paper.schedule(list(reversed(names)), 3)          # same on every rank
    loads = [sum(paper.RUNS[n].cost for n in ns) for ns in plan]
    largest = max(r.cost for r in paper.RUNS.values())
    assert max(loads) - min(loads) <= largest                       # LPT bound


@pytest.mark.serial
def test_unchanged_run_is_reused_changed_one_is_not(paper, tmp_path):
    run = paper.Run("checks/verification", ("clamped-plate", "--nx", "4", "--ny", "4"))
    first = paper.execute("v", run, tmp_path, quick=False)
    assert first["status"] == "completed" and not first["reused"]
    again = paper.execute("v", run, tmp_path, quick=False)
    assert again["reused"]
    changed = paper.Run("checks/verification", ("clamped-plate", "--nx", "2", "--ny", "2"))
    third = paper.execute("v", changed, tmp_path, quick=False)
    assert not third["reused"] and third["status"] == "completed"
    s = json.loads((tmp_path / "runs" / "v" / "summary.json").read_text())
    assert s["status"] == "completed"


@pytest.mark.serial
def test_report_only_names_runs_made_by_other_code(paper, tmp_path, monkeypatch):
    run = paper.Run("checks/verification", ("clamped-plate", "--nx", "2", "--ny", "2"))
    made = paper.execute("v", run, tmp_path, quick=False)
    assert made["status"] == "completed"
    assert paper.existing("v", run, tmp_path, quick=False)["current"]
    other = paper.Run("checks/verification",
                      ("clamped-plate", "--nx", "2", "--ny", "2", "--E", "2e11"))
    record = paper.existing("v", other, tmp_path, quick=False)     # same outputs, other key
    assert record["status"] == "completed" and not record["current"]
    monkeypatch.setitem(paper.RUNS, "v", other)
    text = paper.report(tmp_path, [record], [], {}, None, quick=False)
    assert "0 of 1 runs were made by the code here, 1 by other code" in text
    wall = json.loads((tmp_path / "runs" / "v" / "summary.json").read_text())["wall_time_s"]
    assert f"add up to {wall:.0f} s" in text
    steps = json.loads((tmp_path / "runs" / "v" / "summary.json").read_text()).get("steps", "")
    row = [line for line in text.splitlines() if line.startswith("| v |")]
    assert len(row) == 1 and f"| {steps} |" in row[0]


@pytest.mark.serial
def test_partial_pipeline_reports_itself_and_keeps_the_whole_time(paper, tmp_path,
                                                                  monkeypatch):
    """--only, or a pipeline that reused runs: the runs made in this call, the last whole
    pipeline's wall time kept; one that made every run replaces it."""
    run = paper.Run("checks/verification", ("clamped-plate", "--nx", "2", "--ny", "2"))
    monkeypatch.setitem(paper.RUNS, "v", run)
    made = paper.execute("v", run, tmp_path, quick=False)
    (tmp_path / "paper.md").write_text("Wall time of the whole pipeline: 99 s on 2 cores "
                                       "(1 runs made, 0 reused). Verdicts: .")
    text = paper.report(tmp_path, [made], [], {}, 5.0, quick=False, partial=True)
    assert "Wall time of the whole pipeline: 99 s on 2 cores (1 runs made, 0 reused)." in text
    assert "A partial pipeline (`--only`): 5 s (1 runs made, 0 reused)." in text

    # a whole pipeline that reused a run did not measure the whole: it keeps the time too
    again = paper.existing("v", run, tmp_path, quick=False)
    text = paper.report(tmp_path, [again], [], {}, 3.0, quick=False)
    assert "Wall time of the whole pipeline: 99 s on 2 cores (1 runs made, 0 reused)." in text
    assert "This pipeline: 3 s (0 runs made, 1 reused)." in text
    text = paper.report(tmp_path, [made], [], {}, 7.0, quick=False)
    assert text.count("Wall time of the whole pipeline") == 1
    assert "Wall time of the whole pipeline: 7 s on" in text


def test_source_code_ignores_documentation_not_code(paper, tmp_path):
    """The run key's view of a module: docstrings, comments and blank lines do not count,
    any change of what it computes does."""
    base = 'def f(x):\n    return 2 * x\n'
    variants = {
        "documented": '"""Module."""\n# a comment\n\ndef f(x):\n    """Twice x."""\n'
                      '    return 2 * x  # doubled\n',
        "changed": 'def f(x):\n    return 3 * x\n',
        "string kept": 'def f(x):\n    "not a docstring" + ""\n    return 2 * x\n',
    }
    key = {}
    for name, text in {"base": base, **variants}.items():
        path = tmp_path / f"{name.replace(' ', '_')}.py"
        path.write_text(text)
        key[name] = paper.source_code(path)
    assert key["documented"] == key["base"]
    assert key["changed"] != key["base"] and key["string kept"] != key["base"]
