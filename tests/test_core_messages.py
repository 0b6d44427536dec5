"""B21 of the 0.2 robustness report, the core's side: messages that say what is allowed."""

from __future__ import annotations

from pathlib import Path

import pytest

import deploydyn as dd

ROOT = Path(__file__).resolve().parents[1]


def test_a_body_inertia_says_zero_is_allowed() -> None:
    sc = dd.Scenario.from_toml(ROOT / "examples" / "panels_then_ring.toml")
    with pytest.raises(dd.ConfigError, match=r"inertia_kgm2\[0\]: -1.0 must be >= 0 \(0 for a point mass"):
        sc.with_changes({"bodies.panel_px.inertia_kgm2": [-1.0, 0.02, 0.07]})
    # zero moments are a point mass: accepted, as the message says
    sc.with_changes({"bodies.panel_px.inertia_kgm2": [0.0, 0.0, 0.0]})
    # the carrier is a solid: > 0
    with pytest.raises(dd.ConfigError, match=r"spacecraft.inertia_kgm2\[0\]: 0.0 must be > 0;"):
        sc.with_changes({"spacecraft.inertia_kgm2": [0.0, 4.0, 6.0]})


@pytest.mark.parametrize("key", ["spacecraft.name", "spacecraft.id"])
@pytest.mark.parametrize("value", [" lead", "trail ", "  both  "])
def test_names_with_outer_blanks_are_refused_not_trimmed_by_the_aem(key: str, value: str) -> None:
    with pytest.raises(dd.ConfigError, match="has leading or trailing blanks, which the CCSDS files do not keep"):
        dd.Scenario.paper().with_changes({key: value})


def test_inner_blanks_are_kept() -> None:
    sc = dd.Scenario.paper().with_changes({"spacecraft.name": "RING SAT 1"})
    assert sc.to_dict()["spacecraft"]["name"] == "RING SAT 1"
