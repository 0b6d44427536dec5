"""Fixtures shared by the validation tests (see docs/validation.md)."""

from __future__ import annotations

import pytest

from . import refmodel as R


@pytest.fixture(scope="session")
def paper_dict() -> dict:
    """The built-in paper scenario as a dict (do not mutate: use R.with_changes)."""
    return R.paper_dict()


@pytest.fixture(scope="session")
def paper_tape(paper_dict) -> R.Tape:
    """The paper's tape, drum and law recomputed independently from the scenario numbers."""
    return R.Tape.from_scenario(paper_dict)
