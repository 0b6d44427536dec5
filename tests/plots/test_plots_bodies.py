"""The matplotlib figures with carried bodies: figure 6 has one progress line per body (and the
antenna ring's s, psi, r_k panels), fig10_libration exists exactly when the gravity-gradient
torque is on, and a result without rows writes no figure and says so."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import deploydyn as dd
import numpy as np
import pytest
from deploydyn import plots
from deploydyn.results import Result

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
FASTER = {"simulation.method": "dop853", "simulation.rtol": 1e-8, "simulation.atol": 1e-12}
FIVE = ["fig6_deployment.png", "fig7_inertia.png", "fig8_angles.png", "fig9_rates.png", "momentum_error.png"]


def _run(name: str, **changes: Any) -> dd.Result:
    res = dd.simulate(dd.Scenario.from_toml(EXAMPLES / f"{name}.toml").with_changes({**FASTER, **changes}))
    assert res.status in ("ok", "inaccurate"), res.message
    return res


@pytest.fixture(scope="module")
def panels() -> dd.Result:
    return _run("panels_then_ring", **{"simulation.output_step_s": 2.0})


@pytest.fixture(scope="module")
def boom() -> dd.Result:
    return _run("gg_boom", **{"simulation.output_step_s": 2.0})


@pytest.fixture(scope="module")
def boom_gg() -> dd.Result:
    return _run("gg_boom_capture", **{"simulation.t_end_s": 11640.0, "simulation.output_step_s": 120.0})


def _progress_lines(fig: Any) -> list[str]:
    ax = fig.axes[0]
    return [line.get_label() for line in ax.get_lines()]


def test_fig6_has_one_line_per_body_and_the_ring_panels(panels: dd.Result) -> None:
    fig = plots.fig_deployment(panels)
    assert _progress_lines(fig) == ["panel_px", "panel_mx", "antenna"]
    legend = fig.axes[0].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["panel_px", "panel_mx", "antenna"]
    for line, name in zip(fig.axes[0].get_lines(), ("panel_px", "panel_mx", "antenna"), strict=True):
        np.testing.assert_array_equal(line.get_ydata(), panels[f"{name}_progress"])
    # the antenna ring keeps its s, psi, r_k panels
    assert len(fig.axes) == 4
    assert [ax.get_ylabel() for ax in fig.axes[1:]] == [
        "ring tape length s [m]", "drum angle ψ [rad]", "ring radius $r_k$ [m]",
    ]  # fmt: skip
    np.testing.assert_array_equal(fig.axes[3].get_lines()[0].get_ydata(), panels["antenna_rk_m"])
    assert fig.axes[-1].get_xlabel() == "time t [s]"


def test_fig6_of_a_boom_and_of_a_rigid_body(boom: dd.Result) -> None:
    fig = plots.fig_deployment(boom)
    assert len(fig.axes) == 1 and _progress_lines(fig) == ["boom"]
    rigid = dd.simulate(
        dd.Scenario.paper().with_changes({**FASTER, "antenna": None, "simulation.t_end_s": 20.0})
    )
    fig = plots.fig_deployment(rigid)
    assert len(fig.axes) == 1 and not fig.axes[0].get_lines()
    assert "no carried body" in [t.get_text() for t in fig.axes[0].texts]


def test_fig10_exactly_with_gravity_gradient(tmp_path: Path, boom: dd.Result, boom_gg: dd.Result) -> None:
    with_gg = plots.write_figures(boom_gg, tmp_path / "gg")
    assert sorted(p.name for p in with_gg) == sorted([*FIVE, "fig10_libration.png"])
    assert (tmp_path / "gg" / "fig10_libration.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    without = plots.write_figures(boom, tmp_path / "off")
    assert sorted(p.name for p in without) == sorted(FIVE)
    assert sorted(p.name for p in (tmp_path / "off").iterdir()) == sorted(FIVE)
    with pytest.raises(ValueError, match="zenith_angle_deg"):
        plots.fig_libration(boom)


def test_fig10_content(boom_gg: dd.Result) -> None:
    fig = plots.fig_libration(boom_gg)
    (ax,) = fig.axes
    (line,) = ax.get_lines()
    w_o = math.sqrt(3.986004418e14 / (6378137.0 + 600000.0) ** 3)
    np.testing.assert_allclose(line.get_xdata(), boom_gg.t * w_o / (2 * math.pi))
    np.testing.assert_array_equal(line.get_ydata(), boom_gg["zenith_angle_deg"])
    assert "orbits" in ax.get_xlabel() and ax.get_ylabel().endswith("[deg]")
    assert ax.get_ylim() == (0.0, 180.0)
    cap = boom_gg.scenario.to_dict()["output"]["capture_deg"]
    bands = sorted((p.get_y(), p.get_y() + p.get_height()) for p in ax.patches)  # axhspan: y in data units
    np.testing.assert_allclose(bands, [(0.0, cap), (180.0 - cap, 180.0)])
    state = boom_gg.summary["libration"]["state"]
    assert state in fig._suptitle.get_text()


def test_zero_rows_writes_no_figures(tmp_path: Path, boom_gg: dd.Result, capsys: pytest.CaptureFixture[str]) -> None:
    empty = Result(boom_gg.columns, np.zeros((0, len(boom_gg.columns))), dict(boom_gg.summary, status="failed"),
                   boom_gg.scenario)  # fmt: skip
    assert plots.write_figures(empty, tmp_path) == []
    assert list(tmp_path.iterdir()) == []
    assert "no rows" in capsys.readouterr().err
