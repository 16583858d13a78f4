"""Shared settings of the Python-side tests."""

import os
import pathlib

import gymnasium as gym
import numpy as np
import pytest

CLASSIC = ["CartPole-v1", "Pendulum-v1", "MountainCar-v0", "MountainCarContinuous-v0", "Acrobot-v1"]


@pytest.fixture
def scratch(tmp_path):
    """A fresh directory, also the working directory of the test."""
    old = os.getcwd()
    os.chdir(tmp_path)
    yield pathlib.Path(tmp_path)
    os.chdir(old)


class Corridor(gym.Env):
    """Walk right from cell 0 to cell 5 (reward 1); 30 steps at most."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(0.0, 5.0, shape=(1,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(2)
        self.position, self.t = 0, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.position, self.t = 0, 0
        return np.array([0.0], dtype=np.float32), {}

    def step(self, action):
        self.position = max(0, self.position + (1 if action == 1 else -1))
        self.t += 1
        at_goal = self.position == 5
        obs = np.array([self.position], dtype=np.float32)
        return obs, float(at_goal), at_goal, self.t >= 30 and not at_goal, {}
