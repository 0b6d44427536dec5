"""The `deploydyn` command (issue 2 section 5, issue 5): outputs, exit codes, errors, signals."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import CONTRACT_HEADER, FAST, FAST_DOP853, debris, run_cli

import deploydyn as dd

FIGURES = ["fig6_deployment.png", "fig7_inertia.png", "fig8_angles.png", "fig9_rates.png", "momentum_error.png"]


def _sets(changes: dict) -> list[str]:
    out = []
    for k, v in changes.items():
        out += ["--set", f"{k}={json.dumps(v)}"]
    return out


def assert_usage_error(proc: subprocess.CompletedProcess, *fragments: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("deploydyn: error: "), lines[0]
    for f in fragments:
        assert f in lines[0], (f, lines[0])


# ---------------------------------------------------------------------------------------------
# config
# ---------------------------------------------------------------------------------------------
def test_config_paper_prints_toml_that_round_trips(tmp_path):
    proc = run_cli("config", "paper")
    assert proc.returncode == 0, proc.stderr
    data = tomllib.loads(proc.stdout)
    assert data["spacecraft"]["mass_kg"] == 55.0 and data["simulation"]["method"] == "rk4"
    assert "\n[antenna]\n" in proc.stdout
    p = tmp_path / "paper.toml"
    p.write_text(proc.stdout)
    assert dd.Scenario.from_toml(p) == dd.Scenario.paper()


def test_config_show_validates_and_applies_sets(tmp_path):
    proc = run_cli("config", "show", "--set", "simulation.method=dop853")
    assert proc.returncode == 0 and tomllib.loads(proc.stdout)["simulation"]["method"] == "dop853"
    assert_usage_error(run_cli("config", "show", "--set", "simulation.method=rk45"), "simulation.method", "'rk45'")


# ---------------------------------------------------------------------------------------------
# run: the paper scenario (what `make demo` does)
# ---------------------------------------------------------------------------------------------
def test_run_paper_scenario_writes_every_contract_file(tmp_path):
    out = tmp_path / "paper"
    proc = run_cli("run", "--out", str(out), "--force")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(
        FIGURES + ["summary.json", "timeseries.csv", "massprops.csv", "attitude.aem", "report.html"]
    )
    assert (out / "attitude.aem").read_text().startswith("CCSDS_AEM_VERS = 2.0")
    assert (out / "report.html").stat().st_size < 15e6
    lines = (out / "timeseries.csv").read_text().splitlines()
    assert lines[0].startswith(CONTRACT_HEADER + ",rCx_m,rCy_m,rCz_m,antenna_progress")
    assert len(lines) == 1 + 3001
    assert lines[1].split(",")[0] == "0.0" and lines[-1].split(",")[0] == "300.0"
    summary = json.loads((out / "summary.json").read_text())
    for field in ("deploydyn_version", "scenario", "method", "steps", "rhs_evals", "engine_wall_s", "max_dKN_kgm2_s", "max_Kr_kgm2_s", "final"):
        assert field in summary, field
    assert summary["status"] == "ok" and summary["method"] == "rk4"
    assert summary["scenario"] == dd.Scenario.paper().to_dict()
    assert summary["max_dKN_kgm2_s"] <= 4e-10
    for name in FIGURES:
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    # the summary table
    for label in ("final Krylov [deg]", "total turn [deg]", "max |omega| [rad/s]", "max dKN", "engine time [s]", str(out)):
        assert label in proc.stdout, label
    # the run's wall time and the total with the outputs (figures, report: seconds), both said
    times = {}
    for line in proc.stdout.splitlines():
        for label in ("engine time [s]", "run wall time [s]", "total wall time [s]"):
            if line.startswith(label):
                times[label] = float(line[len(label):].split()[0])
    assert set(times) == {"engine time [s]", "run wall time [s]", "total wall time [s]"}, proc.stdout
    assert times["engine time [s]"] <= times["run wall time [s]"] < times["total wall time [s]"]
    assert "writing its outputs" in proc.stdout
    assert debris(tmp_path) == []
    res = dd.load_results(out)
    assert len(res) == 3001 and res.summary["final"] == summary["final"]


def test_run_with_set_dop853_and_json_output(tmp_path):
    out = tmp_path / "d"
    proc = run_cli("run", "--out", str(out), "--json", "--no-figures", *_sets(FAST_DOP853))
    assert proc.returncode == 0, proc.stderr
    printed = json.loads(proc.stdout)
    assert printed == json.loads((out / "summary.json").read_text())
    assert printed["method"] == "dop853" and printed["scenario"]["simulation"]["method"] == "dop853"


def test_run_scenario_file_quiet(tmp_path):
    sc = dd.Scenario.paper().with_changes(FAST)
    f = tmp_path / "s.toml"
    f.write_text(sc.to_toml())
    out = tmp_path / "o"
    proc = run_cli("run", str(f), "--out", str(out), "--quiet", "--no-figures")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and proc.stderr == ""
    assert len((out / "timeseries.csv").read_text().splitlines()) == 1 + sc.n_rows
    np.testing.assert_array_equal(dd.load_results(out).data, dd.simulate(sc).data)


def test_rigid_scenario_file_runs(tmp_path):
    f = tmp_path / "rigid.toml"
    f.write_text(
        "[spacecraft]\nmass_kg = 50.0\ninertia_kgm2 = [3.0, 4.0, 5.0]\n"
        "[initial]\nrate_rel_orbital_rad_s = [0.01, 0.0, 0.02]\n"
        "[simulation]\nt_end_s = 50.0\nstep_s = 0.01\noutput_step_s = 1.0\n"
    )
    out = tmp_path / "o"
    proc = run_cli("run", str(f), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    res = dd.load_results(out)
    assert res.scenario.rigid and len(res) == 51 and np.all(res["rk_m"] == 0.0)


# ---------------------------------------------------------------------------------------------
# run: bad input -> one line, exit 2, nothing written
# ---------------------------------------------------------------------------------------------
BAD_RUNS = [
    (["--set", "spacecraft.mass_kg=-1"], ["spacecraft.mass_kg", "-1", "allowed: a finite number >= 1e-06"]),
    (["--set", "spacecraft.mas_kg=55"], ["spacecraft.mas_kg", "did you mean 'mass_kg'?"]),
    (["--set", "antena.ring_radius_m=3"], ["antena", "did you mean 'antenna'?"]),
    (["--set", "simulation.step_s=0"], ["simulation.step_s", "0", "> 0"]),
    (["--set", "simulation.method=rk45"], ["simulation.method", "'rk45'", '"rk4" | "dop853"']),
    (["--set", "antenna.tape_thickness_m=0.5"], ["antenna.tape_thickness_m", "0.5", "drum_core_radius_m"]),
    (["--set", "antenna.ring_radius_m=0.1"], ["antenna.ring_radius_m", "0.1", "outer winding radius"]),
    (["--set", "deployment.ramp_s=200"], ["deployment.ramp_s", "200", "150"]),
    (["--set", "initial.krylov_angles_deg=[0, 0]"], ["initial.krylov_angles_deg", "[0, 0]", "3 numbers"]),
    (["--set", "spacecraft.mass_kg=nan"], ["spacecraft.mass_kg", "nan", "finite"]),
    (["--set", "spacecraft.mass_kg=true"], ["spacecraft.mass_kg: True is a boolean, expected a number"]),
    (["--set", "spacecraft.name=5"], ["spacecraft.name: 5 is an integer, expected a string; allowed:"]),  # B21
    (["--set", "simulation.method=[1]"], ["simulation.method: [1] is an array, expected a string; allowed:"]),
    (["--set", 'spacecraft.name="   "'], ["spacecraft.name: '   ' is empty"]),  # B21: the value's blanks kept
    (["--set", "simulation.method"], ["--set 'simulation.method': has no '='", "; allowed: KEY.PATH=VALUE"]),
    (["--set", "simulation.output_step_s=1e-5", "--set", "simulation.step_s=1e-5"], ["30000001", "10000000"]),
    (["--max-rows", "100"], ["3001 output rows", "100"]),
    (["--max-rows", "0"], ["--max-rows"]),
    (["--bogus"], ["unrecognized arguments"]),
    (["missing.toml"], ["missing.toml: scenario file not found; allowed: a path to a scenario TOML file"]),
]


@pytest.mark.parametrize(("args", "fragments"), BAD_RUNS, ids=[" ".join(a) for a, _ in BAD_RUNS])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, args, fragments):
    out = tmp_path / "out" / "run"
    proc = run_cli("run", *args, "--out", str(out), cwd=tmp_path)
    assert_usage_error(proc, *fragments)
    assert not (tmp_path / "out").exists()
    assert proc.stdout == ""


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ("[spacecraft]\nmass_kg = inf\n", ["spacecraft.mass_kg", "inf", "not finite"]),
        ("[spacecraft]\nmass_kg = 'heavy'\n", ["spacecraft.mass_kg", "'heavy'", "expected a number"]),
        ("[antena]\nring_radius_m = 15.0\n", ["antena", "did you mean 'antenna'?"]),
        ("[spacecraft]\ninertia_kgm2 = [[4, 1, 0], [0, 4, 0], [0, 0, 6]]\n", ["spacecraft.inertia_kgm2", "symmetric"]),
        ("[spacecraft\n", ["invalid TOML"]),
    ],
)
def test_bad_scenario_files_are_refused(tmp_path, text, fragments):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "run"
    assert_usage_error(run_cli("run", str(f), "--out", str(out)), *fragments)
    assert not out.exists() and debris(tmp_path) == []


@pytest.mark.parametrize(
    ("t_end", "step", "fragments"),
    [
        ("1.0", "0.3", ["0.3 does not divide simulation.t_end_s = 1.0", "0.25 or 0.333333333333 s",
                        "t_end_s = 0.9 or 1.2 s"]),
        ("300", "7", ["7.0 does not divide simulation.t_end_s = 300.0", "t_end_s = 294.0 or 301.0 s"]),
    ],
)
def test_output_step_not_dividing_t_end_is_refused(tmp_path, t_end, step, fragments):
    """issue 13: an output step that does not divide t_end is refused (one line, exit 2, nothing
    written) rather than ending on a short interval; the message offers steps and end times that
    fit. A dividing step runs: 1.2 s in steps of 0.3 gives 5 rows, the last exactly at 1.2."""
    out = tmp_path / "out" / "run"
    args = ["--set", f"simulation.t_end_s={t_end}", "--set", f"simulation.output_step_s={step}"]
    proc = run_cli("run", *args, "--out", str(out), cwd=tmp_path)
    assert_usage_error(proc, "simulation.output_step_s", *fragments)
    assert not (tmp_path / "out").exists()
    with pytest.raises(dd.ConfigError) as info:
        dd.Scenario.paper().with_changes({"simulation.t_end_s": float(t_end), "simulation.output_step_s": float(step)})
    assert info.value.key == "simulation.output_step_s"
    rigid = {"antenna": None, "deployment": None, "simulation.t_end_s": 1.2, "simulation.output_step_s": 0.3}
    r = dd.simulate(dd.Scenario.paper().with_changes(rigid))
    assert len(r) == 5 and r["t_s"][-1] == 1.2
    assert np.allclose(r["t_s"], [0.0, 0.3, 0.6, 0.9, 1.2], rtol=0, atol=1e-15)


def test_missing_out_is_a_usage_error():
    assert_usage_error(run_cli("run"), "--out")


def test_existing_output_is_refused_unless_force(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert_usage_error(run_cli("run", "--out", str(out), *_sets(FAST)), "not empty", "--force")
    assert (out / "notes.txt").read_text() == "keep me"
    # --force replaces only a deploydyn result (or an empty directory), never other files
    assert_usage_error(run_cli("run", "--out", str(out), "--force", *_sets(FAST)), "not a deploydyn result directory")
    assert (out / "notes.txt").read_text() == "keep me"
    (out / "notes.txt").unlink()
    assert run_cli("run", "--out", str(out), "--quiet", "--no-figures", *_sets(FAST)).returncode == 0
    proc = run_cli("run", "--out", str(out), "--force", "--quiet", "--no-figures", "--no-aem", "--no-report", *_sets(FAST))
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["massprops.csv", "summary.json", "timeseries.csv"]
    assert debris(tmp_path) == []
    # an existing empty directory is fine without --force
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run_cli("run", "--out", str(empty), "--quiet", "--no-figures", *_sets(FAST)).returncode == 0


def test_a_failed_run_keeps_its_rows_and_exits_1(tmp_path):
    out = tmp_path / "f"
    proc = run_cli(
        "run", "--out", str(out), "--quiet", "--no-figures",
        *_sets({**FAST_DOP853, "simulation.rtol": 1e-300, "simulation.atol": 1e-300}),
    )
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("deploydyn: error: the run failed")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["message"]
    res = dd.load_results(out)
    assert res.status == "failed"


# ---------------------------------------------------------------------------------------------
# plot
# ---------------------------------------------------------------------------------------------
def test_plot_redraws_figures_in_another_format(tmp_path):
    out = tmp_path / "r"
    assert run_cli("run", "--out", str(out), "--quiet", "--no-figures", *_sets(FAST)).returncode == 0
    proc = run_cli("plot", str(out), "--format", "svg")
    assert proc.returncode == 0, proc.stderr
    svgs = sorted(p.name for p in out.glob("*.svg"))
    assert svgs == sorted(n.replace(".png", ".svg") for n in FIGURES)
    assert (out / "fig7_inertia.svg").read_text().lstrip().startswith("<?xml")


def test_plot_reports_truncated_and_foreign_results(tmp_path):
    out = tmp_path / "r"
    assert run_cli("run", "--out", str(out), "--quiet", "--no-figures", *_sets(FAST)).returncode == 0
    csv = out / "timeseries.csv"
    csv.write_bytes(csv.read_bytes()[:-10])
    assert_usage_error(run_cli("plot", str(out)), "timeseries.csv", "truncated")
    csv.write_text("a,b\n1,2\n")
    assert_usage_error(run_cli("plot", str(out)), "not a deploydyn time series")
    assert_usage_error(run_cli("plot", str(tmp_path / "nope")), "does not exist")
    assert list(out.glob("*.png")) == []


# ---------------------------------------------------------------------------------------------
# Interruption: a complete result directory or none, no temporary debris
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_a_long_run_leaves_nothing(tmp_path, sig, code):
    out = tmp_path / "long"
    # 6e7 RK4 steps: about 15 s of engine time, far longer than the 3 s before the signal
    long_run = {"simulation.t_end_s": 6000.0, "simulation.step_s": 1e-4, "simulation.output_step_s": 1.0}
    proc = subprocess.Popen(
        [sys.executable, "-m", "deploydyn", "run", "--out", str(out), *_sets(long_run)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    try:
        time.sleep(3.0)
        assert proc.poll() is None, "the long run ended before the signal"
        t0 = time.monotonic()
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=30)
        waited = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, stderr
    assert stderr.strip().splitlines() == [f"deploydyn: interrupted by {signal.Signals(sig).name}; nothing written to {out}"]
    assert waited < 5.0
    assert list(tmp_path.iterdir()) == []


def test_report_rebuilds_report_and_aem_from_saved_results(tmp_path):
    out = tmp_path / "r"
    assert run_cli("run", "--out", str(out), "--quiet", "--no-figures", *_sets(FAST)).returncode == 0
    aem_before = (out / "attitude.aem").read_text().splitlines()
    (out / "report.html").unlink()
    proc = run_cli("report", str(out))
    assert proc.returncode == 0, proc.stderr
    assert (out / "report.html").stat().st_size > 1e6
    # same data lines (the creation date differs)
    after = (out / "attitude.aem").read_text().splitlines()
    assert [l for l in after if not l.startswith("CREATION_DATE")] == [
        l for l in aem_before if not l.startswith("CREATION_DATE")
    ]
    assert_usage_error(run_cli("report", str(tmp_path / "missing")), "does not exist")


def test_version_flag():
    proc = run_cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"deploydyn {dd.__version__}"


def test_module_entry_point_and_console_script_agree():
    script = Path(sys.executable).with_name("deploydyn")
    if not script.exists():  # pragma: no cover - not installed as a console script
        pytest.skip("no deploydyn console script next to the interpreter")
    proc = subprocess.run([str(script), "config", "paper"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout == run_cli("config", "paper").stdout
