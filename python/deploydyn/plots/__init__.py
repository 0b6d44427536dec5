"""Figures: the run's figures (:mod:`deploydyn.plots.figures`, re-exported here; matplotlib is
imported only when one is drawn), the HTML report (:mod:`deploydyn.plots.report`, plotly) and the
summary table the CLI prints (:mod:`deploydyn.plots.summary_table`)."""

from __future__ import annotations

from .figures import (
    FIGURES,
    LIBRATION_FIGURE,
    fig_angles,
    fig_deployment,
    fig_inertia,
    fig_libration,
    fig_momentum_error,
    fig_rates,
    write_figures,
)

__all__ = [
    "FIGURES",
    "fig_deployment",
    "fig_inertia",
    "fig_angles",
    "fig_rates",
    "fig_momentum_error",
    "fig_libration",
    "LIBRATION_FIGURE",
    "write_figures",
]
