"""drl.pettingzoo: PettingZoo's own API test passes on every MPE id, and
drl's multi-agent algorithms train on a user's ParallelEnv."""

import functools

import gymnasium
import numpy as np
import pytest
from pettingzoo import ParallelEnv
from pettingzoo.test import parallel_api_test

import drl
import drl.pettingzoo

MPE = [i for i in drl.env_ids() if i.startswith("MPE/")]


def test_there_are_mpe_ids():
    assert "MPE/simple_spread-v3" in MPE


@pytest.mark.parametrize("env_id", MPE)
def test_the_parallel_api_test_passes(env_id):
    parallel_api_test(drl.pettingzoo.parallel_env(env_id), num_cycles=200)


def test_an_episode_runs_to_its_time_limit_and_seeds_repeat():
    env = drl.pettingzoo.parallel_env("MPE/simple_spread-v3")
    first, _ = env.reset(seed=3)
    again, _ = env.reset(seed=3)
    for a in env.possible_agents:
        np.testing.assert_array_equal(first[a], again[a])
    steps = 0
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        _, rewards, terminations, truncations, _ = env.step(actions)
        steps += 1
    assert steps == 25 and all(truncations.values())
    assert env.state().shape == env.state_space.shape


def test_parallel_env_takes_pettingzoos_keyword_arguments():
    import drl.pettingzoo

    env = drl.pettingzoo.parallel_env("MPE/simple_spread-v3", N=4, max_cycles=10)
    observations, _ = env.reset(seed=1)
    assert len(observations) == 4 and len(env.possible_agents) == 4
    tag = drl.pettingzoo.parallel_env("MPE/simple_tag-v3", num_good=2, num_adversaries=2)
    assert len(tag.possible_agents) == 4
    with pytest.raises(ValueError, match="takes no option"):
        drl.pettingzoo.parallel_env("MPE/simple_spread-v3", n=4)


def test_an_mpe_env_renders_rgb_array_pictures_of_its_bodies():
    env = drl.pettingzoo.parallel_env("MPE/simple_spread-v3", render_mode="rgb_array", N=2)
    env.reset(seed=0)
    first = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    for _ in range(5):
        env.step({a: 4 for a in env.agents})
    assert not np.array_equal(first, env.render())        # the agents moved
    assert drl.pettingzoo.parallel_env("MPE/simple_spread-v3").render() is None
    with pytest.raises(ValueError, match="render_mode"):
        drl.pettingzoo.parallel_env("MPE/simple_spread-v3", render_mode="human")


class Cues(ParallelEnv):
    """Two agents, ten steps: each step each agent sees a cue (one-hot of 0
    or 1, drawn apart for each agent) and earns 1 for naming it. The cue is
    in the observation, so the task needs no memory: a policy that reads it
    scores 10 an episode, one that guesses about 5."""

    metadata = {"name": "cues_v0"}

    def __init__(self):
        self.possible_agents = ["left", "right"]
        self.agents = []
        self._rng = np.random.default_rng(0)
        self._cues = {}
        self._t = 0

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return gymnasium.spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return gymnasium.spaces.Discrete(2)

    def _observe(self):
        self._cues = {a: int(self._rng.integers(2)) for a in self.agents}
        return {a: np.eye(2, dtype=np.float32)[c] for a, c in self._cues.items()}

    def reset(self, seed=None, options=None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.agents, self._t = list(self.possible_agents), 0
        return self._observe(), {a: {} for a in self.agents}

    def step(self, actions):
        rewards = {a: float(actions[a] == self._cues[a]) for a in self.agents}
        self._t += 1
        done = self._t >= 10
        terminations = {a: False for a in self.agents}
        truncations = {a: done for a in self.agents}
        observations = self._observe()
        infos = {a: {} for a in self.agents}
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos


def test_mappo_trains_on_a_parallel_env_written_here(scratch):
    env = Cues()
    parallel_api_test(Cues(), num_cycles=20)
    model = drl.Model("mappo", env, seed=1, num_envs=4, num_steps=50)
    assert model.env_id.startswith("python/Cues-")
    model.learn(8_000, callback=drl.callbacks.EvalCallback(eval_freq=500, n_eval_episodes=3,
                                                           best_model_save_path="best"))
    assert (scratch / "best" / "best_model.zip").exists()
    # The team's episode return is the agents' mean: 10 reads every cue.
    assert model.logger.name_to_value["rollout/ep_rew_mean"] >= 9.0
    # SB3's script, as for the single-agent models: evaluate, save, load
    # (given the env: its class is the user's), predict a batch.
    mean, _ = drl.evaluate_policy(model, Cues(), n_eval_episodes=5)
    assert mean >= 9.5
    model.save("mappo_cues")
    loaded = drl.Model.load("mappo_cues", env=Cues())
    batch = np.stack([np.zeros(loaded.observation_space.shape, dtype=np.float32)] * 3)
    actions, _ = loaded.predict(batch, deterministic=True)
    assert actions.shape == (3, 2)
    assert np.array_equal(actions, model.predict(batch, deterministic=True)[0])
    ippo = drl.Model("ippo", Cues, seed=1)    # a callable making the env works too
    ippo.learn(1_600)
    assert ippo.num_timesteps == 1_600
