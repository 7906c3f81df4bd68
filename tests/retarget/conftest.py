"""Shared fixtures of the retargeting tests: the stand-in body model and a default retargeter (built once)."""

import pytest

from beat2g1.retarget import Retargeter
from beat2g1.smplx import load_body_model, write_standin_body_model


@pytest.fixture(scope="module")
def body(tmp_path_factory):
    return load_body_model(write_standin_body_model(tmp_path_factory.mktemp("body") / "standin.npz"))


@pytest.fixture(scope="module")
def retargeter(body):
    return Retargeter(body)
