"""Shared helpers: the repository's root (for its scenes) and a scene dict to edit."""

from pathlib import Path

import pytest

import parallel_npd as npd

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def tuned_dict():
    """The shipped tuned scene as a dict, outputs off."""
    d = npd.Scene.open("tuned").to_dict()
    d["outputs"] = {}
    return d
