"""drl.pettingzoo: PettingZoo's own API test passes on every MPE id."""

import numpy as np
import pytest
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
