"""The Table I study: one tiny study end to end through the command, its CSV, resuming, the
table and the figure; the Ray backend against a local Ray."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from goop.benchmark import RunSpec, StudyConfig, plan_runs, run_one, run_study
from goop.cli import main
from goop.table1 import PAPER, write_table

TINY = ["--K", "2", "--variations", "1", "--L", "1", "2", "--T", "3", "--turn-length", "3", "--game-length", "3"]


def _rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "results.csv").open() as f:
        return list(csv.DictReader(f))


def test_tiny_study_through_the_command_writes_rows_table_and_figure_and_resumes(tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["benchmark", *TINY, "--output-folder", str(out), "--quiet"]) == 0
    rows = _rows(out)
    assert [(r["method"], r["L"]) for r in rows] == [("baseline", ""), ("ibr", "1"), ("ibr", "2")]
    for r in rows:
        assert not r["error"], r["error"]
        assert float(r["compile_time"]) > 0 and float(r["solve_time"]) > 0
        assert int(r["n_stages"]) == 1 and r["collision"] == "False"
    base, l1, l2 = rows
    assert base["l1"] == "" and float(l1["l1"]) > 0 and float(l2["l1"]) >= 0
    # the baseline's checks against the sequential solution and IBR, from the point it executed
    assert int(base["converged_stages"]) <= int(base["n_stages"]) and int(base["exact_stages"]) <= int(base["n_stages"])
    assert float(base["inner_max"]) >= 0 and float(base["ibr_distance"]) >= 0
    assert abs(float(base["lex_gap_1"])) < 1 and base["lex_gap_2"] != "" and base["lex_gap_3"] == ""  # K = 2
    assert "| lex gap level 1 |" in (out / "table1.md").read_text()
    assert float(l2["iterations"]) > float(l1["iterations"])  # L = 2 ran a second IBR iteration (no wall-time
    # comparison here: timings are the benchmark's output, not something a test on a shared machine can assert)
    table = (out / "table1.md").read_text()
    assert "| Baseline |" in table and "| L=1 |" in table and "| L=2 |" in table
    assert "44.5 s" in table and "3.28e-04" in table  # the paper's figures beside ours
    assert "baseline / IBR(L=1) solve time" in table
    assert (out / "table1.png").stat().st_size > 1000
    # resume: nothing to run again, the CSV is unchanged
    before = (out / "results.csv").read_text()
    assert main(["benchmark", *TINY, "--output-folder", str(out), "--quiet"]) == 0
    assert (out / "results.csv").read_text() == before
    # the report alone, from the CSV
    (out / "table1.md").unlink()
    assert main(["benchmark", "--report-only", "--output-folder", str(out), "--quiet"]) == 0
    assert "| L=2 |" in (out / "table1.md").read_text()
    assert main(["benchmark", "--report-only", "--output-folder", str(tmp_path / "empty"), "--quiet"]) == 2
    # a larger study over the same folder runs only the missing rows
    assert main(["benchmark", "--K", "2", "--variations", "1", "--L", "1", "2", "3", "--T", "3", "--turn-length",
                 "3", "--game-length", "3", "--no-baseline", "--output-folder", str(out), "--quiet"]) == 0
    assert [(r["method"], r["L"]) for r in _rows(out)] == [("baseline", ""), ("ibr", "1"), ("ibr", "2"), ("ibr", "3")]


def test_study_plan_and_bad_values():
    cfg = StudyConfig(variations=2, L_values=(1, 5))
    runs = plan_runs(cfg)
    assert len(runs) == 2 * 2 * 3 and runs[0] == RunSpec(2, "baseline", None, 0)
    assert len({r.key for r in runs}) == len(runs)
    with pytest.raises(ValueError, match="K"):
        StudyConfig(K_values=(4,))
    with pytest.raises(ValueError, match="T_l"):
        StudyConfig(T=2, T_l=3)
    assert main(["benchmark", "--T", "0", "--output-folder", "/tmp/never"]) == 2
    row = run_one(RunSpec(2, "nonsense", None, 0), StudyConfig(T=2, T_l=1, T_g=1))
    assert "unknown study method" in row["error"]  # a failed run is a row, not an exception
    assert set(PAPER["solve"][2]) == {"baseline", 1, 2, 3, 5, 10, 20, 1000}


def test_table_from_rows_has_ratio_and_growth(tmp_path):
    rows = []
    for K, base, ibr in ((2, 10.0, 0.1), (3, 100.0, 0.2)):
        common = dict(K=K, scenario="x", variation=0, T=3, T_l=3, T_g=3, compile_time=1.0, n_stages=1,
                      converged_stages=1, fallbacks=0, iterations=1, collision=False, goals_reached=0,
                      ambulance_progress=1.0, wall_time=1.0, error="")
        rows.append({**common, "method": "baseline", "L": "", "solve_time": base, "stage_time_mean": base, "l1": ""})
        rows.append({**common, "method": "ibr", "L": 1, "solve_time": ibr, "stage_time_mean": ibr, "l1": 1e-3})
    text = write_table(rows, tmp_path / "t.md")
    assert "K = 2: baseline / IBR(L=1) solve time = 100.0" in text
    assert "K = 3: baseline / IBR(L=1) solve time = 500.0" in text
    assert "baseline: solve time K=3 / K=2 = 10.00" in text and "IBR (L=1): solve time K=3 / K=2 = 2.00" in text


def test_script_wrapper_help():
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, str(root / "scripts" / "reproduce_table1.py"), "--help"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "--quick" in done.stdout and "--backend" in done.stdout


def test_ray_backend_on_a_local_ray(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        cfg = StudyConfig(K_values=(2,), variations=1, L_values=(1,), baseline=False, T=3, T_l=3, T_g=3)
        rows = run_study(cfg, tmp_path, workers=2, backend="ray", progress=False)
    finally:
        ray.shutdown()
    assert [(r["method"], r["L"], r["error"]) for r in rows] == [("ibr", "1", "")]
    assert float(rows[0]["solve_time"]) > 0


@pytest.mark.parametrize("flags, word", [
    (["--L", "0"], "--L"), (["--K", "4"], "--K"), (["--T", "0"], "--T"), (["--T", "2", "--turn-length", "3"], "T_l"),
    (["--workers", "0"], "--workers"), (["--variations", "-1"], "--variations"),
    (["--baseline-max-wall-time", "-5"], "baseline_max_wall_time")])
def test_bad_study_values_are_one_line_and_exit_2_before_anything_is_written(tmp_path, capsys, flags, word):
    out = tmp_path / "study"
    assert main(["benchmark", *flags, "--output-folder", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("goop: error:") and word in err[0]
    assert not out.exists()


@pytest.mark.slow
def test_an_interrupted_study_resumes_without_redoing_or_losing_a_row(tmp_path):
    import os
    import signal
    import time

    out, N = tmp_path / "study", 20
    argv = [sys.executable, "-m", "goop.cli", "benchmark", "--K", "2", "--variations", str(N), "--L", "1", "--T", "3",
            "--turn-length", "3", "--game-length", "30", "--no-baseline", "--output-folder", str(out), "--quiet"]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not ((out / "results.csv").exists() and len(_rows(out)) >= 1):
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    first = _rows(out)
    assert 1 <= len(first) < N  # stopped mid-study, the finished rows kept
    assert not any(r["error"] for r in first)  # the run the signal hit is not written as a result
    assert subprocess.run(argv, timeout=120).returncode == 0
    rows = _rows(out)
    keys = [(r["method"], r["L"], r["variation"]) for r in rows]
    assert sorted(keys) == sorted(("ibr", "1", str(v)) for v in range(N))  # none lost, none twice
    assert rows[:len(first)] == first  # the finished rows were not redone


def test_a_row_finishing_after_a_stop_is_not_written(tmp_path):
    calls = []

    def stop():  # asked for while the second run is in flight
        calls.append(1)
        return len(calls) >= 2

    cfg = StudyConfig(K_values=(2,), variations=3, L_values=(1,), baseline=False, T=3, T_l=3, T_g=3)
    with pytest.raises(KeyboardInterrupt):
        run_study(cfg, tmp_path, progress=False, stop=stop)
    assert [r["variation"] for r in _rows(tmp_path)] == ["0"]
