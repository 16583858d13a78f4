"""Training from Python: ``drl.train`` runs what ``drl train`` runs."""

import copy
import itertools
import pathlib
import re
import time

import numpy as np
import gymnasium as gym

from . import _drl
from .spaces import to_dict

_registered = itertools.count(1)


class _Adapter:
    """A ``gymnasium.Env`` seen through drl's env contract (flat float32
    observations as lists, actions from drl)."""

    def __init__(self, env):
        self.env = env
        self._obs = to_dict(env.observation_space)
        self._act = to_dict(env.action_space)
        self._discrete = isinstance(env.action_space, gym.spaces.Discrete)
        self._shape = getattr(env.action_space, "shape", None)
        self._info_mask = None

    def observation_space(self):
        return self._obs

    def action_space(self):
        return self._act

    def reset(self, seed):
        obs, info = self.env.reset(seed=seed)
        self._info_mask = info.get("action_mask") if isinstance(info, dict) else None
        return np.asarray(obs, dtype=np.float32).ravel().tolist()

    def action_mask(self):
        """The legal actions now, as sb3-contrib's MaskablePPO reads them:
        the env's ``action_masks()``, else the last ``info["action_mask"]``;
        None for an env that masks nothing."""
        masks = getattr(self.env, "action_masks", None)
        if callable(masks):
            return [bool(m) for m in np.asarray(masks()).ravel()]
        if self._info_mask is not None:
            return [bool(m) for m in np.asarray(self._info_mask).ravel()]
        return None

    def step(self, action):
        if self._discrete:
            action = int(action)
        else:
            action = np.asarray(action, dtype=self.env.action_space.dtype).reshape(self._shape)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._info_mask = info.get("action_mask") if isinstance(info, dict) else None
        flat = np.asarray(obs, dtype=np.float32).ravel().tolist()
        return flat, float(reward), bool(terminated), bool(truncated)


_registered_spaces = {}
"""The spaces ``(observation, action)`` (dicts) of each env registered from
Python in this process, by id."""


def _is_known(env_id):
    try:
        _drl.env_builtin(env_id)
        return True
    except ValueError:
        return False


def register(env, env_id=None):
    """Registers a user's env under a drl id and returns the id.

    ``env`` is a ``gymnasium.Env`` (each copy drl makes beyond the first is
    a ``copy.deepcopy`` of it) or a callable that returns a new one. Its
    time limit, if any, is its own (wrap it in ``TimeLimit``). Without
    ``env_id`` the id is ``python/<ClassName>-<n>``, the first ``n`` that
    no env of this process has."""
    spaces = {}

    def adapter(instance):
        made = _Adapter(instance)
        spaces.setdefault("both", (made.observation_space(), made.action_space()))
        return made

    if isinstance(env, gym.Env):
        first = [env]

        def factory():
            return adapter(first.pop() if first else copy.deepcopy(env))

        name = type(env.unwrapped).__name__
    elif callable(env):
        def factory():
            return adapter(env())

        name = getattr(env, "__name__", "env")
    else:
        raise TypeError("env must be a drl id, a gymnasium.Env or a callable returning one")
    if env_id is None:
        env_id = f"python/{name}-{next(_registered)}"
        while _is_known(env_id):
            env_id = f"python/{name}-{next(_registered)}"
    _drl.register_env(env_id, factory, None, f"the Python env {name}")
    _registered_spaces[env_id] = spaces["both"]
    return env_id


def train(algo, env=None, steps=None, seed=1, out=None, num_envs=None, threads=None,
          checkpoint_every=None, eval_every=None, eval_episodes=None, tensorboard=True,
          **hyperparameters):
    """Trains ``algo`` as ``drl train`` does and returns the run directory.

    ``env`` is a drl id (default: the algorithm's own), a ``gymnasium.Env``
    or a callable returning one (stepped through Python: slower, but every
    agent trains on it). Keyword arguments are hyperparameters
    (``learning_rate=1e-3``, ``net_arch=[64, 64]``), typed as the
    algorithm's config takes them. ``threads`` gives this run a compute pool
    of its own. Bad input raises ``ValueError`` with drl's message, a failed
    run ``RuntimeError``, Ctrl-C ``KeyboardInterrupt`` once the checkpoint
    is saved; the GIL is released while Rust trains.
    """
    env_id = None
    if isinstance(env, str):
        env_id = env
    elif env is not None:
        env_id = register(env)
    if out is None:
        label = re.sub(r"[^A-Za-z0-9._-]", "-", env_id or "default")
        out = pathlib.Path("runs") / f"{algo}-{label}-{seed}-{int(time.time() * 1000)}"
    if num_envs is not None:
        hyperparameters["num_envs"] = int(num_envs)
    as_int = lambda v: None if v is None else int(v)  # noqa: E731
    _drl.train(algo, env_id, as_int(steps), int(seed), str(out), as_int(threads),
               as_int(checkpoint_every), as_int(eval_every), as_int(eval_episodes),
               bool(tensorboard), hyperparameters)
    return pathlib.Path(out)


class Policy:
    """A trained run's greedy policy: ``act(obs)`` is the action ``drl eval``
    takes (an int for discrete actions, a float32 array for a box)."""

    def __init__(self, run_dir, best=False):
        self._policy = _drl.Policy(str(run_dir), best)
        self.env_id = self._policy.env_id

    def act(self, obs):
        action = self._policy.act(np.asarray(obs, dtype=np.float32))
        if isinstance(action, list):
            return np.asarray(action)
        return action


def load(run_dir, best=False):
    """The greedy policy of the run in ``run_dir`` (``best``: of its best
    evaluation during training)."""
    return Policy(run_dir, best=best)
