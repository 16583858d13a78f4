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

    metadata = {"render_modes": ["rgb_array"], "is_parallelizable": True, "render_fps": 10}

    def __init__(self, env_id, render_mode=None, **kwargs):
        self._own_thread()
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        self._env = _drl.ParallelEnv(env_id, _options(kwargs))
        if render_mode == "rgb_array" and not self._env.can_render:
            raise ValueError(f"{env_id} cannot be drawn: render_mode must be None")
        self.env_id = env_id
        self.metadata = {**DrlParallelEnv.metadata, "name": env_id}
        self.render_mode = render_mode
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
        """With ``render_mode="rgb_array"``, the picture of the current
        state (every body on the plane, as drl's GIFs draw it), a
        ``[height, width, 3]`` uint8 array; None otherwise."""
        self._check_thread()
        if self.render_mode != "rgb_array":
            return None
        return self._env.render()

    def close(self):
        pass


def parallel_env(env_id, render_mode=None, **kwargs):
    """The drl multi-agent env ``env_id`` as a PettingZoo ``ParallelEnv``,
    with PettingZoo's keyword arguments (``N``, ``local_ratio`` and
    ``max_cycles`` for simple_spread; ``num_good``, ``num_adversaries``,
    ``num_obstacles`` and ``max_cycles`` for simple_tag) and
    ``render_mode=None|"rgb_array"``."""
    return DrlParallelEnv(env_id, render_mode=render_mode, **kwargs)
