"""Shared fixtures: composing configs the way the command line does."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")


@pytest.fixture
def compose():
    from steamlab.api import compose as _compose

    return _compose


def small_overrides(*extra: str) -> list[str]:
    """A fast run: 16 x 12 x 20 cells, 30 steps, no progress bar."""
    return ["grid.shape=[16,12,20]", "run.steps=30", "run.progress=false", "output.fields_every=10", *extra]
