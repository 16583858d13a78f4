"""drl's vector envs as a Stable-Baselines3 ``VecEnv``, so SB3's agents
train on them unchanged::

    from stable_baselines3 import PPO
    import drl.sb3
    model = PPO("MlpPolicy", drl.sb3.VecEnv("CartPole-v1", 8)).learn(100_000)

SB3 resets an env in the step that ends its episode; the last observation
is in ``infos[i]["terminal_observation"]`` and a time-limit cut is marked
``infos[i]["TimeLimit.truncated"]``, as SB3's own ``DummyVecEnv`` reports
them, and the finished episode's return, length and time are in
``infos[i]["episode"]`` as ``VecMonitor`` puts them (so SB3 logs
``rollout/ep_rew_mean`` without a monitor wrapper). Importing this module
needs stable-baselines3.
"""

import time

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv as _Sb3VecEnv

from .envs import DrlVectorEnv


class VecEnv(_Sb3VecEnv):
    """``num_envs`` copies of the drl env ``env_id`` for SB3.

    ``render_mode="rgb_array"`` makes ``render()`` tile every env's picture
    (SB3's ``get_images``). The attributes ``get_attr`` reads and
    ``set_attr`` writes are the vector env's own, the same for every env
    (drl's envs have no Python object each); ``env_method`` runs
    ``render`` (each env's picture) and ``get_wrapper_attr`` (``get_attr``).
    """

    def __init__(self, env_id, num_envs, render_mode=None, **kwargs):
        self._envs = DrlVectorEnv(env_id, num_envs, autoreset_mode=AutoresetMode.SAME_STEP,
                                  copy=False, render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        super().__init__(num_envs, self._envs.single_observation_space,
                         self._envs.single_action_space)
        self._actions = None
        self._seed = None
        self.env_id = env_id
        self._returns = np.zeros(num_envs)
        self._lengths = np.zeros(num_envs, dtype=np.int64)
        self._start = time.perf_counter()

    def reset(self):
        obs, _ = self._envs.reset(seed=self._seed)
        self._seed = None
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return obs.copy()

    def seed(self, seed=None):
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def step_async(self, actions):
        self._actions = actions

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self._envs.step(self._actions)
        dones = terminated | truncated
        self._returns += rewards
        self._lengths += 1
        infos = [{} for _ in range(self.num_envs)]
        if info:
            for i in np.flatnonzero(info["_final_obs"]):
                infos[i]["terminal_observation"] = info["final_obs"][i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        for i in np.flatnonzero(dones):
            infos[i]["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i]),
                                   "t": round(time.perf_counter() - self._start, 6)}
            self._returns[i] = 0.0
            self._lengths[i] = 0
        return obs.copy(), rewards.astype(np.float32), dones, infos

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name, None) for _ in self._indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self, attr_name, value)

    def get_images(self):
        frames = self._envs.render()
        if frames is None:
            raise ValueError("images need render_mode='rgb_array'")
        return list(frames)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        indices = self._indices(indices)
        if method_name == "render":
            frames = self.get_images()
            return [frames[i] for i in indices]
        if method_name == "get_wrapper_attr":
            return self.get_attr(*args, indices=indices, **kwargs)
        raise AttributeError(
            f"drl's envs have no Python object each, so no method {method_name!r}: "
            f"env_method runs 'render' and 'get_wrapper_attr'")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._indices(indices)]

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
