"""Shared fixtures: the repository root and one nominal solve for the whole session."""

from pathlib import Path

import pytest

import ghv

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def nominal() -> "ghv.Solution":
    """The nominal scenario (`ghv solve` without a file), solved once (a cold solve, ~6 s)."""
    return ghv.solve(ghv.Scenario.nominal())
