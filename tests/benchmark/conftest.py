"""Fixtures shared by the scoring tests."""

import pytest

from beat2g1.dataset import open_dataset


@pytest.fixture(scope="module")
def dataset(demo_run):
    """The demo run's dataset (``tests/conftest.py`` ``demo_run``)."""
    return open_dataset(demo_run[0] / "dataset")
