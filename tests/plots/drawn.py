"""Helpers of the report tests: the geometry the report draws, read back from its parts."""

from __future__ import annotations

from typing import Any

import numpy as np


def ring_geometry(geo: dict[str, Any], name: str = "antenna") -> dict[str, np.ndarray]:
    """A ring body's drawn drum and ring (from the core's sketch, points in B): per frame the drum
    centre (mid-point of the two cap centres), the drum radius (rim distance from its axis), the
    ring centre and radius."""
    drum = next(p for p in geo["parts"] if p["body"] == name and "drum" in p["name"])["pts"]
    ring = next(p for p in geo["parts"] if p["body"] == name and "ring" in p["name"])["pts"]
    caps = drum[:, -2:, :]
    centre = caps.mean(axis=1)
    axis = (caps[:, 1] - caps[:, 0]) / np.linalg.norm(caps[:, 1] - caps[:, 0], axis=1)[:, None]
    rim = drum[:, :-2, :] - centre[:, None, :]
    along = np.einsum("nmi,ni->nm", rim, axis)
    radial = rim - along[..., None] * axis[:, None, :]
    ring_centre = ring[:, :-1, :].mean(axis=1)
    return {
        "drum_center": centre,
        "r_L": np.linalg.norm(radial, axis=2).mean(axis=1),
        "r_L_spread": np.ptp(np.linalg.norm(radial, axis=2), axis=1),
        "ring_centre": ring_centre,
        "r_k": np.linalg.norm(ring[:, :-1, :] - ring_centre[:, None, :], axis=2).mean(axis=1),
    }
