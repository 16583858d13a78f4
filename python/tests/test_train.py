"""drl.train runs what `drl train` runs, on drl's envs and on a user's
gymnasium.Env; drl.load gives the greedy policy; errors carry drl's text."""

import csv
import os
import pathlib
import shutil
import subprocess

import gymnasium as gym
import numpy as np
import pytest

import drl
from conftest import Corridor


def metrics(run):
    """metrics.csv without its wall-time column."""
    with open(pathlib.Path(run) / "metrics.csv") as f:
        return [row[:1] + row[2:] for row in csv.reader(f)]


def drl_binary():
    """The `drl` command line: $DRL_BIN, or `drl` on the PATH."""
    return os.environ.get("DRL_BIN") or shutil.which("drl")


def test_train_gives_the_cli_s_run_number_for_number(scratch):
    settings = ["--set", "learning_starts=200", "--set", "train_freq=50", "--set", "net_arch=[32]"]
    run = drl.train("dqn", env="CartPole-v1", steps=1500, seed=4, out="py", learning_starts=200,
                    train_freq=50, net_arch=[32])
    assert run == pathlib.Path("py") and (run / "checkpoint.safetensors").exists()
    binary = drl_binary()
    if binary is None:
        pytest.skip("set DRL_BIN to the drl binary to compare with it")
    subprocess.run([binary, "train", "dqn", "--env", "CartPole-v1", "--steps", "1500", "--seed",
                    "4", "--out", "cli", *settings], check=True, capture_output=True)
    assert metrics("py") == metrics("cli")
    with open("py/losses.csv") as a, open("cli/losses.csv") as b:
        assert a.read() == b.read()


def test_load_acts_as_drl_eval_does(scratch):
    run = drl.train("ppo", env="CartPole-v1", steps=30_000, seed=2, out="ppo")
    policy = drl.load(run)
    assert policy.env_id == "CartPole-v1"
    env = drl.make("CartPole-v1")
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        action = policy.act(obs)
        assert isinstance(action, int)
        obs, reward, terminated, truncated, _ = env.step(action)
        total += reward
        done = terminated or truncated
    assert total > 100, total


def test_every_agent_trains_on_a_users_gymnasium_env(scratch):
    run = drl.train("dqn", env=Corridor(), steps=3000, seed=1, out="corridor",
                    learning_starts=300, train_freq=10, net_arch=[32], exploration_fraction=0.3)
    policy = drl.load(run)
    env = Corridor()
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        obs, reward, terminated, truncated, _ = env.step(policy.act(obs))
        if terminated or truncated:
            break
    assert terminated and reward == 1.0, "the greedy policy walks to the goal"
    # A factory works too, for agents that make several copies.
    run = drl.train("ppo", env=Corridor, steps=2048, seed=1, out="factory", num_envs=2,
                    num_steps=64)
    assert (run / "metrics.csv").exists()


def test_errors_are_python_exceptions_with_drls_message(scratch):
    with pytest.raises(ValueError, match="unknown env"):
        drl.train("ppo", env="CartPole-v9", steps=100)
    with pytest.raises(ValueError, match="no_such_setting"):
        drl.train("ppo", env="CartPole-v1", steps=100, no_such_setting=1)
    with pytest.raises(ValueError, match="algorithm"):
        drl.train("no-such-algo", steps=100)
    with pytest.raises(ValueError, match="not a run directory"):
        drl.load("missing")
    with pytest.raises(TypeError):
        drl.train("ppo", env=42)
    # Hostile values are bad input, refused before anything is written.
    with pytest.raises(ValueError, match="learning_rate"):
        drl.train("ppo", env="CartPole-v1", steps=300, out="inf-lr", learning_rate=float("inf"))
    assert not (scratch / "inf-lr").exists()
    with pytest.raises(ValueError, match="threads"):
        drl.train("ppo", env="CartPole-v1", steps=300, out="threads", threads=10**6)
    with pytest.raises(ValueError, match="num_envs"):
        drl.make_vec("CartPole-v1", 10**9)


class _PickEach(gym.Env):
    """Six cells, each to be picked once (a repeat ends the game with -1);
    the legal picks are its ``action_masks()`` (sb3-contrib's way) or, with
    ``via_info``, ``info["action_mask"]``."""

    def __init__(self, via_info=False):
        self.observation_space = gym.spaces.Box(0.0, 1.0, (6,), np.float32)
        self.action_space = gym.spaces.Discrete(6)
        self.via_info = via_info

    def _out(self):
        info = {"action_mask": ~self.picked} if self.via_info else {}
        return self.picked.astype(np.float32), info

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.picked = np.zeros(6, dtype=bool)
        return self._out()

    def step(self, action):
        if self.picked[action]:
            obs, info = self._out()
            return obs, -1.0, True, False, info
        self.picked[action] = True
        obs, info = self._out()
        return obs, 1.0, bool(self.picked.all()), False, info

    def action_masks(self):
        return ~self.picked


@pytest.mark.parametrize("via_info", [False, True])
def test_a_python_env_that_masks_its_actions_is_played_among_the_legal_ones(tmp_path, via_info):
    make = _PickEachInfo if via_info else _PickEach
    run = drl.train("ppo", make, steps=1024, out=str(tmp_path / "run"), tensorboard=False,
                    num_envs=2, num_steps=64)
    returns = [float(row["episode_return"]) for row in
               csv.DictReader(open(pathlib.Path(run) / "metrics.csv"))]
    assert len(returns) > 100
    assert set(returns) == {6.0}, "an illegal pick was made"


class _PickEachInfo(_PickEach):
    """The same game with its mask in ``info`` only."""

    action_masks = None

    def __init__(self):
        super().__init__(via_info=True)
