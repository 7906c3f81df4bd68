"""Fixtures shared by the scoring tests."""

import pytest

from beat2g1.dataset import open_dataset


@pytest.fixture(scope="session")
def dataset(demo_run):
    """The demo run's dataset (``tests/conftest.py`` ``demo_run``)."""
    return open_dataset(demo_run[0] / "dataset")


@pytest.fixture(scope="session")
def reference(dataset):
    """The val split's references, prepared once for every scoring test: what it holds (motions, onsets, the BA
    normaliser, the reference's physical series filled on first use) depends on the scoring protocol's
    beat-alignment, contact and dynamics settings only, the defaults everywhere here; the bootstrap and FGD sizes
    each test picks are its own."""
    from benchmark.scoring import ScoreConfig, prepare_reference

    return prepare_reference(dataset, ScoreConfig())
