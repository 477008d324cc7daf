"""Shared pytest fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def scenarios_dir() -> Path:
    """The bundled SUMO scenario folders."""
    return REPO / "sumo_scenarios"


@pytest.fixture(scope="session")
def highway_mixed(scenarios_dir: Path) -> Path:
    """The bundled plain-SUMO scenario (no scenario.toml) that ``safegap attach`` runs on."""
    return scenarios_dir / "highway-mixed" / "highway-mixed.sumocfg"
