"""Issue 20, section 6: output writers and result/ledger integrity (robustness audit 0.2).

- B1: output options never replace what is not a plain file of the same kind (the sweep ledger,
  a result's own files, device nodes, FIFOs, links); errors name the user's path, not the
  temporary file's.
- B2 + B3: a resumed design or sweep is refused when its base scenario (resolved, with
  ``[set]``) or the content of a table file it reads changed.
- B4: a result with a table body or a table law reads back after the table moves or the
  directory is copied (the copy in ``DIR/tables``); relative table paths resolve against the
  scenario (or sweep, design) file, also with ``--set``.
- B16: a tampered sweep ledger is one line (exit 2) in every reader.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import sqlite3
from pathlib import Path

import deploydyn as dd
import pytest
from conftest import hinge_base_toml, run_cli
from deploydyn._output import OWN_FILES, OutputRefused, check_output_file, write_atomic
from deploydyn.config import ConfigError, input_fingerprint
from deploydyn.design import design
from deploydyn.io import load_results, write_results
from deploydyn.io.results_dir import ResultsError
from deploydyn.sweeps import SweepError, load_sweep, run_sweep

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SHORT = {
    "simulation.t_end_s": 2.0,
    "simulation.output_step_s": 1.0,
    "simulation.step_s": 0.01,
    "deployment.duration_s": 2.0,
    "deployment.ramp_s": 0.5,
}


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("res") / "r"
    write_results(dd.simulate(dd.Scenario.paper().with_changes(SHORT)), out, figures=False, report=False)
    return out


SWEEP = """\
base = "paper"
[sampling]
mode = "random"
n = 4
seed = 1
[vary]
"initial.rate_rel_orbital_rad_s[0]" = { uniform = [-0.01, 0.01] }
"simulation.t_end_s" = { values = [2.0] }
"""


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sw")
    (d / "s.toml").write_text(SWEEP)
    run_sweep(d / "s.toml", d / "sw", quiet=True, threads=1)
    return d / "sw"


def _bytes(p: Path) -> bytes:
    return p.read_bytes()


# --------------------------------------------------------------------------------------------
# B1: output options
# --------------------------------------------------------------------------------------------
def test_export_refuses_the_results_own_files(result_dir: Path) -> None:
    before = {n: _bytes(result_dir / n) for n in ("timeseries.csv", "summary.json", "attitude.aem")}
    for fmt, name in (("--czml", "timeseries.csv"), ("--oem", "summary.json"), ("--czml", "massprops.parquet")):
        r = run_cli("export", str(result_dir), fmt, "--out", str(result_dir / name))
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and "keeps it for itself" in r.stderr and "allowed:" in r.stderr, r.stderr
    assert {n: _bytes(result_dir / n) for n in before} == before
    assert not (result_dir / "massprops.parquet").exists()  # would make the directory hold two formats
    load_results(result_dir)
    # its own earlier export is replaced (the default path, twice)
    for _ in range(2):
        r = run_cli("export", str(result_dir), "--oem", "--quiet")
        assert r.returncode == 0, r.stderr
    assert (result_dir / "orbit.oem").read_text().startswith("CCSDS_OEM_VERS")


def test_export_refuses_special_files_links_and_other_kinds(result_dir: Path, tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.oem"
    os.mkfifo(fifo)
    victim = tmp_path / "victim.oem"
    victim.write_text("precious\n")
    link = tmp_path / "link.oem"
    link.symlink_to(victim)
    dangling = tmp_path / "dangling.czml"
    dangling.symlink_to(tmp_path / "nowhere.czml")
    other = tmp_path / "notes.txt.bak"
    other.write_text("mine\n")
    cases = {
        str(fifo): "is a FIFO",
        str(link): "is a symbolic link",
        str(dangling): "is a symbolic link",
        str(tmp_path): "is a directory",
        str(other): "does not end in",
        "/proc/version": "does not end in",
        str(tmp_path / "nodir" / "x.oem"): "does not exist",
    }
    for out, why in cases.items():
        fmt = "--czml" if out.endswith(".czml") else "--oem"
        r = run_cli("export", str(result_dir), fmt, "--out", out)
        assert r.returncode == 2, (out, r.stderr)
        line = r.stderr.strip()
        assert "\n" not in line and why in line and out in line and ".tmp-" not in line, line
    assert fifo.is_fifo() and link.is_symlink() and victim.read_text() == "precious\n"
    assert dangling.is_symlink() and not (tmp_path / "nowhere.czml").exists()
    assert other.read_text() == "mine\n" and not (tmp_path / "nodir").exists()


def test_sweep_outputs_keep_the_ledger_and_other_directories(sweep_dir: Path, result_dir: Path, tmp_path: Path) -> None:
    ledger = _bytes(sweep_dir / "sweep.sqlite")
    ts = _bytes(result_dir / "timeseries.csv")
    fifo = tmp_path / "p.png"
    os.mkfifo(fifo)
    for args in (
        ["sweep-export", str(sweep_dir), "--format", "csv", "--output", str(sweep_dir / "sweep.sqlite")],
        ["sweep-export", str(sweep_dir), "--format", "csv", "--output", str(result_dir / "timeseries.csv")],
        ["sweep-export", str(sweep_dir), "--format", "parquet", "--output", str(sweep_dir / "sweep.sqlite-wal")],
        ["sweep-plot", str(sweep_dir), "--x", "initial.rate_rel_orbital_rad_s[0]", "--y", "max_omega_rad_s",
         "--output", str(fifo)],
        ["sweep-plot", str(sweep_dir), "--x", "initial.rate_rel_orbital_rad_s[0]", "--y", "max_omega_rad_s",
         "--output", str(result_dir / "fig8_angles.png")],
    ):
        r = run_cli(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.count("\n") == 1 and "allowed:" in r.stderr, r.stderr
    assert _bytes(sweep_dir / "sweep.sqlite") == ledger and _bytes(result_dir / "timeseries.csv") == ts
    assert fifo.is_fifo() and not (sweep_dir / "sweep.sqlite-wal").exists()
    assert len(load_sweep(sweep_dir)) == 4
    # a plain earlier export is replaced
    for _ in range(2):
        r = run_cli("sweep-export", str(sweep_dir), "--format", "csv", "--output", str(tmp_path / "s.csv"))
        assert r.returncode == 0, r.stderr
    assert (tmp_path / "s.csv").read_text().startswith("run_id,")


def test_sensitivity_outputs_refuse_a_special_file(tmp_path: Path) -> None:
    from deploydyn.sweeps.sensitivity import SensitivityResult, write_outputs

    os.mkfifo(tmp_path / "sensitivity.csv")
    res = SensitivityResult("sobol", ["k"], ["m"], [], [], 0)
    with pytest.raises(OutputRefused, match="sensitivity.csv .*is a FIFO"):
        write_outputs(tmp_path, res)
    assert (tmp_path / "sensitivity.csv").is_fifo()


def test_the_own_file_patterns_cover_every_figure_and_output_name() -> None:
    import re

    from deploydyn.design.search import LEDGER_NAME as DESIGN_LEDGER
    from deploydyn.io.aem import AEM_NAME
    from deploydyn.io.results_dir import CSV_NAME, SUMMARY_NAME
    from deploydyn.plots.figures import FIGURES, LIBRATION_FIGURE
    from deploydyn.plots.report import REPORT_NAME
    from deploydyn.sweeps.ledger import LEDGER_NAME, LOCK_NAME, TIMESERIES_DIR

    own = {kind: pats for _, kind, pats in OWN_FILES}
    names = [f"{s}.{f}" for s in [*FIGURES, LIBRATION_FIGURE[0]] for f in ("png", "svg", "pdf")]
    names += [AEM_NAME, CSV_NAME, SUMMARY_NAME, REPORT_NAME, "massprops.nc", "timeseries.parquet", "tables"]
    for n in names:
        assert any(re.fullmatch(p, n) for p in own["result"]), n
    for n in (LEDGER_NAME, LOCK_NAME, TIMESERIES_DIR, LEDGER_NAME + "-wal"):
        assert any(re.fullmatch(p, n) for p in own["sweep"]), n
    assert any(re.fullmatch(p, DESIGN_LEDGER) for p in own["design"])
    for n in ("deploydyn.czml", "orbit.oem", "sweep.csv", "sensitivity.csv", "plot_a_vs_b.png"):
        assert not any(re.fullmatch(p, n) for pats in own.values() for p in pats), n


def test_files_inside_a_deploydyn_folder_are_refused(result_dir: Path, sweep_dir: Path, tmp_path: Path) -> None:
    (sweep_dir / "timeseries").mkdir(exist_ok=True)
    for p in (sweep_dir / "timeseries" / "x.csv", result_dir / "tables" / "x.csv"):
        if not p.parent.exists():
            p.parent.mkdir()
        with pytest.raises(OutputRefused, match="keeps it for itself"):
            check_output_file(p, (".csv",))
    assert check_output_file(tmp_path / "new.csv", (".csv",)) == tmp_path / "new.csv"
    with pytest.raises(OutputRefused, match="names a folder"):
        check_output_file(str(tmp_path) + "/", (".csv",))


def test_a_fault_while_writing_names_the_users_file_and_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "x.czml"

    def full(tmp: Path) -> None:
        tmp.write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError) as e:
        write_atomic(target, full)
    assert e.value.filename == str(target) and e.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []


def test_report_on_a_full_disk_names_the_report(result_dir: Path, tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("plotly")
    from deploydyn.plots.report import write_report

    res = load_results(result_dir)

    def full(self, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OSError) as e:
        write_report(res, tmp_path / "report.html")
    assert e.value.filename == str(tmp_path / "report.html")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------------
# B16: tampered sweep ledgers
# --------------------------------------------------------------------------------------------
def _tamper(d: Path, sql: str) -> None:
    con = sqlite3.connect(d / "sweep.sqlite")
    with con:
        con.execute(sql)
    con.close()


@pytest.mark.parametrize(
    ("sql", "why"),
    [
        ("update runs set max_omega_rad_s='abc' where run_id=3", "run 3 has 'abc' in the REAL column 'max_omega_rad_s'"),
        ("update runs set rhs_evals=2.5 where run_id=1", "run 1 has 2.5 in the INTEGER column 'rhs_evals'"),
        ("update runs set status=x'00ff' where run_id=0", "run 0 has b'\\x00\\xff' in the TEXT column 'status'"),
        ("update meta set value='{bad' where key='parameters'", "meta 'parameters' is not JSON"),
        ("update meta set value='[1, 2]' where key='parameters'", "meta 'parameters' is [1, 2]"),
        ("update meta set value='many' where key='n_runs'", "meta 'n_runs' is 'many'"),
    ],
)
def test_a_tampered_ledger_is_one_line(sweep_dir: Path, tmp_path: Path, sql: str, why: str) -> None:
    d = tmp_path / "sw"
    shutil.copytree(sweep_dir, d)
    _tamper(d, sql)
    with pytest.raises(SweepError, match="is damaged") as e:
        load_sweep(d)
    assert why in str(e.value) and "\n" not in str(e.value)
    for args in (["sweep-export", str(d), "--format", "csv"],
                 ["sweep-plot", str(d), "--x", "initial.rate_rel_orbital_rad_s[0]", "--y", "max_omega_rad_s"]):
        r = run_cli(*args)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "is damaged" in r.stderr, r.stderr
    if "meta" in sql:  # the driver reads the meta when it resumes
        (tmp_path / "s.toml").write_text(SWEEP)
        r = run_cli("sweep", str(tmp_path / "s.toml"), "--out", str(d), "--quiet")
        assert r.returncode == 2 and "is damaged" in r.stderr and "--restart" in r.stderr, r.stderr


def test_a_tampered_sample_plan_is_one_line(tmp_path: Path) -> None:
    pytest.importorskip("SALib")
    (tmp_path / "b.toml").write_text(dd.Scenario.paper().with_changes(SHORT).to_toml())
    (tmp_path / "s.toml").write_text(
        'base = "b.toml"\n[sampling]\nmode = "saltelli"\nn = 2\nseed = 1\n[vary]\n'
        '"initial.rate_rel_orbital_rad_s[0]" = { uniform = [-0.01, 0.01] }\n'
        '"initial.rate_rel_orbital_rad_s[1]" = { uniform = [-0.01, 0.01] }\n'
    )
    run_sweep(tmp_path / "s.toml", tmp_path / "sw", quiet=True, threads=1)
    for value in ("{bad", '{"names": "x"}'):
        _tamper(tmp_path / "sw", f"update meta set value='{value}' where key='sample_plan'")
        r = run_cli("sweep-sensitivity", str(tmp_path / "sw"), "--method", "sobol")
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "meta 'sample_plan'" in r.stderr, r.stderr


# --------------------------------------------------------------------------------------------
# B2 + B3: resume checks on what the runs read
# --------------------------------------------------------------------------------------------
def _truss_case(d: Path, t_end: float = 4.0) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    shutil.copy(EXAMPLES / "table_truss.csv", d / "table_truss.csv")
    text = (EXAMPLES / "table_truss.toml").read_text()
    text = text.replace("t_end_s = 300.0", f"t_end_s = {t_end}")
    (d / "table_truss.toml").write_text(text)
    return d / "table_truss.toml"


def _double_table(p: Path) -> None:
    out = []
    for line in p.read_text().splitlines():
        if line.startswith("#") or line.startswith("t_s"):
            out.append(line)
        else:
            v = line.split(",")
            out.append(",".join([v[0], *(repr(2 * float(x)) for x in v[1:])]))
    p.write_text("\n".join(out) + "\n")


TRUSS_SWEEP = """\
base = "table_truss.toml"
[sampling]
mode = "random"
n = 4
seed = 1
[vary]
"initial.rate_rel_orbital_rad_s[0]" = { uniform = [-0.001, 0.001] }
"""


def test_the_fingerprint_follows_the_table_content(tmp_path: Path) -> None:
    sc = dd.Scenario.from_toml(_truss_case(tmp_path))
    a = input_fingerprint([sc])
    assert list(a["files"]) == [str(tmp_path / "table_truss.csv")]
    os.utime(tmp_path / "table_truss.csv", (1, 1))  # the time is not the content
    assert input_fingerprint([sc]) == a
    _double_table(tmp_path / "table_truss.csv")
    b = input_fingerprint([sc])
    assert b["scenario"] == a["scenario"] and b["files"] != a["files"]


def test_a_sweep_resume_refuses_a_changed_table(tmp_path: Path) -> None:
    _truss_case(tmp_path)
    (tmp_path / "s.toml").write_text(TRUSS_SWEEP)
    run_sweep(tmp_path / "s.toml", tmp_path / "sw", quiet=True, threads=1)
    con = sqlite3.connect(tmp_path / "sw" / "sweep.sqlite")  # = a sweep interrupted after 2 runs
    with con:
        con.execute("delete from runs where run_id >= 2")
    con.close()
    _double_table(tmp_path / "table_truss.csv")
    with pytest.raises(SweepError, match=r"the content of the table file .*table_truss\.csv changed.*--restart"):
        run_sweep(tmp_path / "s.toml", tmp_path / "sw", quiet=True, threads=1)
    assert len(load_sweep(tmp_path / "sw")) == 2  # nothing was added
    r = run_cli("sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "sw"), "--quiet")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "allowed:" in r.stderr, r.stderr
    rep = run_sweep(tmp_path / "s.toml", tmp_path / "sw", quiet=True, threads=1, restart=True)
    assert rep.ran == 4
    # the same content written again is the same input: the resume goes on
    (tmp_path / "table_truss.csv").write_bytes((tmp_path / "table_truss.csv").read_bytes())
    assert run_sweep(tmp_path / "s.toml", tmp_path / "sw", quiet=True, threads=1).ran == 0


def test_a_sweep_over_table_files_resolves_and_hashes_them(tmp_path: Path, monkeypatch) -> None:
    _truss_case(tmp_path)
    shutil.copy(tmp_path / "table_truss.csv", tmp_path / "b.csv")
    _double_table(tmp_path / "b.csv")
    text = TRUSS_SWEEP.replace("n = 4", "n = 2") + '"bodies.truss.file" = { values = ["table_truss.csv", "b.csv"] }\n'
    (tmp_path / "s.toml").write_text(text)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # relative to the sweep file, not the current directory
    run_sweep(tmp_path / "s.toml", tmp_path / "sw", quiet=True, threads=1)
    df = load_sweep(tmp_path / "sw")
    assert set(df["status"]) <= {"ok", "inaccurate"}
    assert {Path(v).name for v in df["bodies.truss.file"]} <= {"table_truss.csv", "b.csv"}
    _double_table(tmp_path / "b.csv")
    with pytest.raises(SweepError, match=r"table file .*b\.csv changed"):
        run_sweep(tmp_path / "s.toml", tmp_path / "sw", quiet=True, threads=1)


def _hinge_base(d: Path, law: str) -> None:
    (d / "base.toml").write_text(hinge_base_toml(law, """t_end_s = 10.0
output_step_s = 0.5
method = "dop853"
rtol = 1e-8"""))


DESIGN = """\
base = "base.toml"
{set}
[free]
"bodies.panel.law.start_s" = {{ bounds = [0.0, 4.0] }}
[objective]
minimize = "max_omega_rad_s"
[optimizer]
budget = 4
seed = 1
"""


def test_a_design_resume_refuses_a_changed_base(tmp_path: Path) -> None:
    _hinge_base(tmp_path, "start_s = 1.0\nduration_s = 4.0\nramp_s = 1.0")
    (tmp_path / "d.toml").write_text(DESIGN.format(set=""))
    first = design(tmp_path / "d.toml", out=tmp_path / "o", compare=False, figures=False)
    (tmp_path / "base.toml").write_text((tmp_path / "base.toml").read_text().replace("mass_kg = 2.0", "mass_kg = 20.0"))
    with pytest.raises(ConfigError, match=r"design\.sqlite: holds a design of other inputs \(the resolved base scenario changed"):
        design(tmp_path / "d.toml", out=tmp_path / "o", compare=False, figures=False)
    assert json.loads((tmp_path / "o" / "design.json").read_text())["best_objective"] == first.best_objective
    r = run_cli("design", str(tmp_path / "d.toml"), "--out", str(tmp_path / "o"), "--no-compare", "--no-figures", "--quiet")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--restart" in r.stderr, r.stderr
    again = design(tmp_path / "d.toml", out=tmp_path / "o", compare=False, figures=False, restart=True)
    chk = dd.simulate(dd.Scenario.from_toml(tmp_path / "o" / "best.toml"))
    assert chk.summary["max_omega_rad_s"] == pytest.approx(again.best_objective, rel=1e-12)


def test_a_design_resume_refuses_a_changed_table_law_set_in_the_design(tmp_path: Path, monkeypatch) -> None:
    _hinge_base(tmp_path, "start_s = 1.0\nduration_s = 4.0\nramp_s = 1.0")
    (tmp_path / "smooth.csv").write_text("t_s,progress\n0,0\n2,0.5\n4,1\n")
    sets = '[set]\n"bodies.panel.law" = { shape = "table", file = "smooth.csv" }'
    (tmp_path / "d.toml").write_text(DESIGN.format(set=sets))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # [set]'s file resolves against the design file
    design(tmp_path / "d.toml", out=tmp_path / "o", compare=False, figures=False)
    # best.toml names the table absolutely: it runs from anywhere
    best = dd.Scenario.from_toml(tmp_path / "o" / "best.toml")
    assert best.get("bodies.panel.law.file") == str(tmp_path / "smooth.csv")
    (tmp_path / "smooth.csv").write_text("t_s,progress\n0,0\n1,0.5\n4,1\n")
    with pytest.raises(ConfigError, match=r"the content of the table file .*smooth\.csv changed"):
        design(tmp_path / "d.toml", out=tmp_path / "o", compare=False, figures=False)


# --------------------------------------------------------------------------------------------
# B4: self-contained results and relative table paths
# --------------------------------------------------------------------------------------------
def test_a_result_reads_back_after_its_table_moves_or_it_is_copied(tmp_path: Path) -> None:
    case = tmp_path / "case"
    sc = dd.Scenario.from_toml(_truss_case(case))
    res = dd.simulate(sc)
    out = write_results(res, tmp_path / "res", figures=False, report=False)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tables"]["bodies.truss.file"]["file"] == "tables/truss.csv"
    assert summary["scenario"]["bodies"][0]["file"] == str(case / "table_truss.csv")  # where it came from
    assert (out / "tables" / "truss.csv").read_bytes() == (case / "table_truss.csv").read_bytes()
    (case / "table_truss.csv").rename(case / "moved.csv")
    back = load_results(out)
    assert back.scenario.get("bodies.truss.file") == str((out / "tables" / "truss.csv").resolve())
    assert (back.data == res.data).all()
    copy = tmp_path / "other" / "res"
    shutil.copytree(out, copy)
    shutil.rmtree(out)
    assert (load_results(copy).data == res.data).all()
    for args in (["report", str(copy), "--quiet"], ["export", str(copy), "--czml", "--quiet"]):
        if args[0] == "report":
            pytest.importorskip("plotly")
        r = run_cli(*args)
        assert r.returncode == 0, r.stderr


def test_a_table_law_result_is_self_contained(tmp_path: Path) -> None:
    _hinge_base(tmp_path, 'shape = "table"\nfile = "smooth.csv"\nstart_s = 1.0')
    (tmp_path / "smooth.csv").write_text("t_s,progress\n0,0\n2,0.5\n4,1\n")
    out = write_results(dd.simulate(dd.Scenario.from_toml(tmp_path / "base.toml")), tmp_path / "r", figures=False, report=False)
    assert json.loads((out / "summary.json").read_text())["tables"] == {
        "bodies.panel.law.file": {"file": "tables/panel.law.csv", "sha256": json.loads(
            (out / "summary.json").read_text())["tables"]["bodies.panel.law.file"]["sha256"]}
    }
    (tmp_path / "smooth.csv").unlink()
    assert load_results(out).scenario.get("bodies.panel.law.file").endswith("tables/panel.law.csv")


@pytest.mark.parametrize(
    ("change", "why"),
    [
        (lambda d, s: (d / "tables" / "truss.csv").write_text("t_s\n0\n"), "differs from the table the run read"),
        (lambda d, s: (d / "tables" / "truss.csv").unlink(), "is missing: the copy of the table"),
        (lambda d, s: s.__setitem__("tables", {"bodies.truss.file": {"file": "../../x.csv", "sha256": "0"}}),
         "has the tables entry"),
        (lambda d, s: s.__setitem__("tables", {"bodies.nobody.file": {"file": "tables/truss.csv", "sha256": "0"}}),
         "has the tables entry"),
        (lambda d, s: s.__setitem__("tables", [1]), "'tables' field that is not an object"),
    ],
)
def test_a_tampered_table_copy_is_refused(tmp_path: Path, change, why: str) -> None:
    sc = dd.Scenario.from_toml(_truss_case(tmp_path / "case", t_end=1.0))
    out = write_results(dd.simulate(sc), tmp_path / "res", figures=False, report=False)
    s = json.loads((out / "summary.json").read_text())
    change(out, s)
    (out / "summary.json").write_text(json.dumps(s))
    with pytest.raises(ResultsError, match=why):
        load_results(out)


def test_set_table_paths_resolve_against_the_scenario_file(tmp_path: Path) -> None:
    case = tmp_path / "sub"
    _truss_case(case, t_end=1.0)
    shutil.copy(case / "table_truss.csv", case / "t2.csv")
    r = run_cli("run", "sub/table_truss.toml", "--out", "sub/rel", "--set", 'bodies.truss.file="t2.csv"',
                "--quiet", "--no-figures", "--no-report", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads((case / "rel" / "summary.json").read_text())
    assert s["scenario"]["bodies"][0]["file"] == str(case / "t2.csv")
    # read back from another directory, and from one where the tables are gone
    shutil.move(str(case / "rel"), str(tmp_path / "rel"))
    shutil.rmtree(case)
    r = run_cli("export", "rel", "--oem", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr


def test_a_relative_path_without_a_file_resolves_against_the_current_directory(tmp_path: Path, monkeypatch) -> None:
    _truss_case(tmp_path)
    monkeypatch.chdir(tmp_path)
    d = dd.Scenario.from_toml("table_truss.toml").to_dict()
    csv = str(tmp_path / "table_truss.csv")
    d["bodies"][0]["file"] = "table_truss.csv"
    assert dd.Scenario.from_dict(d).get("bodies.truss.file") == csv
    (tmp_path / "sub").mkdir()
    shutil.copy(csv, tmp_path / "sub" / "table_truss.csv")
    sc = dd.Scenario.paper().with_changes({"bodies": d["bodies"]}, base_dir=tmp_path / "sub")
    assert sc.get("bodies.truss.file") == str(tmp_path / "sub" / "table_truss.csv")
    again = sc.with_changes({"simulation.t_end_s": 5.0}, base_dir=tmp_path / "nowhere")
    assert again.get("bodies.truss.file") == str(tmp_path / "sub" / "table_truss.csv")  # absolute already
