"""Sweep sampling designs and dispersions: lhs/sobol/halton (scipy.stats.qmc), saltelli/morris
(SALib) plans, truncnormal and normal_vec, and the one-line hint when the extra is missing."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from deploydyn.cli import sweep as sweep_cli
from deploydyn.sweeps.spec import Sweep, runs_of

R = "initial.rate_rel_orbital_rad_s"


def sweep(mode: str, n: int | None, vary: str, seed: int = 1, extra: str = "") -> Sweep:
    n_line = "" if n is None else f"n = {n}\n"
    return Sweep.from_toml_str(
        f'base = "paper"\n[sampling]\nmode = "{mode}"\n{n_line}seed = {seed}\n{extra}\n[vary]\n{vary}\n'
    )


UNIF3 = "".join(f'"{R}[{i}]" = {{ uniform = [0.0, 1.0] }}\n' for i in range(3))


@pytest.mark.parametrize("mode", ["lhs", "sobol", "halton"])
def test_qmc_modes_are_seeded_and_reproducible(mode: str) -> None:
    a = sweep(mode, 64, UNIF3, seed=5).sample()
    b = sweep(mode, 64, UNIF3, seed=5).sample()
    c = sweep(mode, 64, UNIF3, seed=6).sample()
    assert a == b and a != c
    x = np.asarray(a)
    assert x.shape == (64, 3) and np.all((x >= 0.0) & (x < 1.0))
    # the cube is covered: every octant holds points, no two runs coincide
    octants = {tuple(row) for row in (x >= 0.5).astype(int)}
    assert len(octants) == 8 and len({tuple(r) for r in a}) == 64


def test_lhs_has_one_sample_per_stratum_in_every_dimension() -> None:
    n = 37
    x = np.asarray(sweep("lhs", n, UNIF3, seed=2).sample())
    for j in range(3):
        assert sorted(np.floor(x[:, j] * n).astype(int).tolist()) == list(range(n))


def test_sobol_power_of_two_is_balanced() -> None:
    n = 128
    sw = sweep("sobol", n, UNIF3, seed=3)
    u = sw.unit_sample()
    for j in range(3):  # a (0, m, 1)-net in every dimension: one point per interval of 1/n
        assert sorted(np.floor(u[:, j] * n).astype(int).tolist()) == list(range(n))
    for j, k in ((0, 1), (0, 2), (1, 2)):  # and in pairs (t <= 1): every 1/8 x 1/8 box holds two
        boxes = np.zeros((8, 8), dtype=int)
        for a, b in zip(u[:, j], u[:, k], strict=True):
            boxes[int(a * 8), int(b * 8)] += 1
        assert boxes.min() == boxes.max() == 2
    assert "n is not a power of 2" not in "\n".join(sw.describe())
    assert "n is not a power of 2" in "\n".join(sweep("sobol", 100, UNIF3).describe())
    assert len(sweep("sobol", 100, UNIF3).sample()) == 100  # allowed, with the note


def test_halton_fills_the_strata_evenly() -> None:
    n = 256
    x = np.asarray(sweep("halton", n, UNIF3, seed=4).sample())
    for j in range(3):
        counts = np.bincount(np.floor(x[:, j] * 8).astype(int), minlength=8)
        assert counts.min() >= n / 8 - 2 and counts.max() <= n / 8 + 2


def _truncnorm_mean(mu: float, sd: float, lo: float, hi: float) -> float:
    phi = lambda z: math.exp(-0.5 * z * z) / math.sqrt(2 * math.pi)  # noqa: E731
    cdf = lambda z: 0.5 * (1 + math.erf(z / math.sqrt(2)))  # noqa: E731
    a, b = (lo - mu) / sd, (hi - mu) / sd
    return mu + sd * (phi(a) - phi(b)) / (cdf(b) - cdf(a))


@pytest.mark.parametrize("mode", ["random", "lhs", "halton"])
def test_truncnormal_stays_in_bounds_with_the_closed_form_mean(mode: str) -> None:
    mu, sd, lo, hi = 0.148, 0.01, 0.145, 0.17  # asymmetric: the mean moves right of mu
    vary = f'"antenna.tape_linear_density_kg_m" = {{ truncnormal = [{mu}, {sd}, {lo}, {hi}] }}\n'
    x = np.asarray([r[0] for r in sweep(mode, 4000, vary, seed=7).sample()])
    assert x.min() >= lo and x.max() <= hi
    expect = _truncnorm_mean(mu, sd, lo, hi)
    assert expect - mu > 0.003
    tol = 4 * sd / math.sqrt(len(x)) if mode == "random" else 2e-5
    assert abs(x.mean() - expect) < tol, (x.mean(), expect)


@pytest.mark.parametrize("mode", ["random", "lhs"])
def test_normal_vec_is_one_normal_dimension_per_component(mode: str) -> None:
    vary = f'"{R}" = {{ normal_vec = [[0.0, 0.001, -0.002], [0.01, 0.02, 0.05]] }}\n'
    sw = sweep(mode, 3000, vary, seed=11)
    assert sw.keys == [f"{R}[0]", f"{R}[1]", f"{R}[2]"]
    assert all(p.group == R and p.dist == "normal" for p in sw.params)
    x = np.asarray(sw.sample())
    tol = 0.05 if mode == "random" else 0.01
    for j, (m, s) in enumerate(((0.0, 0.01), (0.001, 0.02), (-0.002, 0.05))):
        assert abs(x[:, j].std() / s - 1) < tol
        assert abs(x[:, j].mean() - m) < 4 * s / math.sqrt(len(x))
    assert abs(np.corrcoef(x.T)[0, 1]) < 0.08  # independent components
    sc = sw.scenario(sw.sample()[0])
    assert sc.get(R) == list(sw.sample()[0])


def test_values_in_a_cube_mode_is_a_uniform_choice() -> None:
    vary = '"simulation.method" = { values = ["rk4", "dop853", "rk45"] }\n' + f'"{R}[0]" = {{ uniform = [0, 1] }}\n'
    s = sweep("lhs", 300, vary, seed=1).sample()
    counts = {m: sum(r[0] == m for r in s) for m in ("rk4", "dop853", "rk45")}
    assert counts == {"rk4": 100, "dop853": 100, "rk45": 100}  # one stratum per run: exact thirds


def test_plan_run_counts_and_records() -> None:
    v2 = f'"{R}[0]" = {{ uniform = [0, 1] }}\n"{R}[1]" = {{ normal = [0, 0.01] }}\n'
    sw = sweep("saltelli", 16, v2)
    assert sw.n_runs == 16 * (2 * 2 + 2) == runs_of("saltelli", 16, 2) and len(sw.sample()) == sw.n_runs
    sw1 = sweep("saltelli", 16, v2, extra="calc_second_order = false")
    assert sw1.n_runs == 16 * 4 and sw1.plan["calc_second_order"] is False
    mo = sweep("morris", 5, v2, extra="levels = 6")
    assert mo.n_runs == 5 * 3 and mo.plan["levels"] == 6 and mo.plan["n_runs"] == 15
    u = mo.unit_sample()
    assert set(np.round(u.ravel() * 6 - 0.5, 9)) <= set(range(6))  # stratum centres
    assert sw.plan["names"] == sw.keys and sw.plan["seed"] == 1
    assert sweep("lhs", 4, v2).plan is None
    assert sweep("saltelli", 16, v2).sample() == sw.sample()  # reproducible


@pytest.mark.parametrize(
    ("mode", "n", "vary", "extra", "expected"),
    [
        ("lhs", None, UNIF3, "", "sampling.n: is missing"),
        ("latin", 4, UNIF3, "", '"lhs" | "sobol" | "halton" | "saltelli" | "morris"'),
        ("lhs", 4, UNIF3, "calc_second_order = true", "calc_second_order: True is only for saltelli mode"),
        ("saltelli", 4, UNIF3, "levels = 4", "levels: 4 is only for morris mode"),
        ("morris", 4, UNIF3, "levels = 5", "levels: 5 is not an even integer"),
        ("saltelli", 4, UNIF3, 'calc_second_order = "yes"', "calc_second_order: 'yes' is not a boolean"),
        ("lhs", 4, f'"{R}[0]" = {{ truncnormal = [0, 0.01, 0.1, 0.0] }}', "", "truncnormal: [0, 0.01, 0.1, 0.0] needs lo < hi"),
        ("lhs", 4, f'"{R}[0]" = {{ truncnormal = [0, 0.01] }}', "", "is not [mean, std, lo, hi]"),
        ("lhs", 4, f'"{R}[0]" = {{ truncnormal = [0, 0.001, 1, 2] }}', "", "more than 37 std"),
        ("lhs", 4, f'"{R}" = {{ normal_vec = [[0, 0], [0.01, 0.01]] }}', "", "normal_vec[0]: [0, 0] is not (the 3 means)"),
        ("lhs", 4, f'"{R}" = {{ normal_vec = [[0, 0, 0], [0.01, 0, 0.01]] }}', "", "normal_vec[1][1]"),
        ("lhs", 4, '"deployment.duration_s" = { normal_vec = [[0], [1]] }', "", "key that is not a vector"),
        ("grid", None, f'"{R}" = {{ normal_vec = [[0, 0, 0], [1, 1, 1]] }}', "", "not allowed in grid mode"),
        ("lhs", 4, f'"{R}" = {{ uniform = [0, 1] }}', "", "or { normal_vec = [[means], [stds]] }"),
        (
            "lhs",
            4,
            f'"{R}" = {{ normal_vec = [[0, 0, 0], [1, 1, 1]] }}\n"{R}[1]" = {{ uniform = [0, 1] }}',
            "",
            "is the same key as",
        ),
        ("saltelli", 400000, UNIF3, "", "more than the limit of 1000000"),
    ],
)
def test_sampling_errors_are_one_line(mode: str, n: int | None, vary: str, extra: str, expected: str) -> None:
    from deploydyn.errors import SweepError

    with pytest.raises(SweepError) as ei:
        sweep(mode, n, vary + "\n", extra=extra)
    msg = str(ei.value)
    assert expected in msg and "\n" not in msg, msg


def _hide(monkeypatch: pytest.MonkeyPatch, *mods: str) -> None:
    for m in mods:
        monkeypatch.setitem(sys.modules, m, None)


@pytest.mark.parametrize(
    ("mode", "hidden", "feature"),
    [
        ("lhs", ("scipy", "scipy.stats", "scipy.stats.qmc"), "lhs sampling"),
        ("saltelli", ("SALib", "SALib.sample", "SALib.sample.sobol"), "saltelli sampling"),
    ],
)
def test_missing_extra_is_a_one_line_hint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], mode: str, hidden: tuple[str, ...], feature: str
) -> None:
    p = tmp_path / "s.toml"
    p.write_text(f'base = "paper"\n[sampling]\nmode = "{mode}"\nn = 4\n[vary]\n{UNIF3}')
    _hide(monkeypatch, *hidden)
    code = sweep_cli.main(["sweep", str(p), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"deploydyn: error: {feature} needs the 'analysis' extra: pip install 'deploydyn[analysis]'\n"
    assert not (tmp_path / "out").exists()
