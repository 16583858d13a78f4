"""drl's multi-agent envs (MPE) as PettingZoo ``ParallelEnv``s.

    import drl.pettingzoo
    env = drl.pettingzoo.parallel_env("MPE/simple_spread-v3")
    observations, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

The dynamics are drl's port of mpe2's (``drl.env_ids()`` lists the ``MPE/``
ids). Importing this module needs pettingzoo.
"""

import functools

import numpy as np
from pettingzoo import ParallelEnv

from . import _drl
from .envs import _OwnThread, _options
from .spaces import from_dict


class DrlParallelEnv(_OwnThread, ParallelEnv):
    """One of drl's multi-agent envs, stepped in Rust."""

    metadata = {"render_modes": [], "is_parallelizable": True}

    def __init__(self, env_id, **kwargs):
        self._own_thread()
        self._env = _drl.ParallelEnv(env_id, _options(kwargs))
        self.env_id = env_id
        self.metadata = {**DrlParallelEnv.metadata, "name": env_id}
        self.render_mode = None
        self.possible_agents = list(self._env.possible_agents)
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.state_space = from_dict(self._env.state_space())
        self.agents = []

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return from_dict(self._env.observation_space(self._index[agent]))

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return from_dict(self._env.action_space(self._index[agent]))

    def reset(self, seed=None, options=None):
        self._check_thread()
        rows = self._env.reset(seed)
        self.agents = list(self._env.agents)
        observations = {a: rows[self._index[a]] for a in self.agents}
        return observations, {a: {} for a in self.agents}

    def step(self, actions):
        self._check_thread()
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(f"actions for agents that are not live: {sorted(unknown)}")
        ordered = [actions.get(a) for a in self.possible_agents]
        rows, rewards, terminations, truncations, acted = self._env.step(ordered)
        live = [a for a in self.possible_agents if acted[self._index[a]]]
        self.agents = list(self._env.agents)
        pick = lambda values: {a: values[self._index[a]] for a in live}
        observations = {a: rows[self._index[a]] for a in live}
        return (observations, pick([float(r) for r in rewards]), pick(terminations),
                pick(truncations), {a: {} for a in live})

    def state(self):
        return self._env.state()

    def render(self):
        return None

    def close(self):
        pass


def parallel_env(env_id, **kwargs):
    """The drl multi-agent env ``env_id`` as a PettingZoo ``ParallelEnv``,
    with PettingZoo's keyword arguments (``N``, ``local_ratio`` and
    ``max_cycles`` for simple_spread; ``num_good``, ``num_adversaries``,
    ``num_obstacles`` and ``max_cycles`` for simple_tag)."""
    return DrlParallelEnv(env_id, **kwargs)
