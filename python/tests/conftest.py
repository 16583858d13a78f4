"""Shared settings of the Python-side tests."""

import os
import pathlib

import pytest

CLASSIC = ["CartPole-v1", "Pendulum-v1", "MountainCar-v0", "MountainCarContinuous-v0", "Acrobot-v1"]


@pytest.fixture
def scratch(tmp_path):
    """A fresh directory, also the working directory of the test."""
    old = os.getcwd()
    os.chdir(tmp_path)
    yield pathlib.Path(tmp_path)
    os.chdir(old)
