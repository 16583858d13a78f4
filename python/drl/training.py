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


class _ParallelAdapter:
    """A PettingZoo ``ParallelEnv`` seen through drl's multi-agent env
    contract: every possible agent's observation concatenated in agent
    order (zeros for agents not live), one action or None per possible
    agent. Its global state is ``env.state()`` when the env declares a
    ``state_space``, else the concatenated observations."""

    def __init__(self, env):
        self.env = env
        self.names = list(env.possible_agents)
        self._observation = [env.observation_space(a) for a in self.names]
        self._action = [env.action_space(a) for a in self.names]
        self._dims = [int(gym.spaces.flatdim(space)) for space in self._observation]
        declared = getattr(env, "state_space", None)
        self._has_state = isinstance(declared, gym.spaces.Space)
        self._state = to_dict(declared) if self._has_state else to_dict(
            gym.spaces.Box(-np.inf, np.inf, shape=(sum(self._dims),), dtype=np.float32))
        self._last = [0.0] * sum(self._dims)

    def possible_agents(self):
        return self.names

    def observation_space(self, i):
        return to_dict(self._observation[i])

    def action_space(self, i):
        return to_dict(self._action[i])

    def state_space(self):
        return self._state

    def _rows(self, observations):
        rows = []
        for name, dim in zip(self.names, self._dims):
            if name in observations:
                rows.append(np.asarray(observations[name], dtype=np.float32).ravel())
            else:
                rows.append(np.zeros(dim, dtype=np.float32))
        self._last = np.concatenate(rows).tolist()
        return self._last

    def _live(self):
        index = {name: i for i, name in enumerate(self.names)}
        return [index[a] for a in self.env.agents]

    def reset(self, seed):
        observations, _ = self.env.reset(seed=seed)
        return self._rows(observations), self._live()

    def step(self, actions):
        live = set(self.env.agents)
        chosen = {}
        for name, space, action in zip(self.names, self._action, actions):
            if action is None or name not in live:
                continue
            if isinstance(space, gym.spaces.Discrete):
                chosen[name] = int(action)
            else:
                chosen[name] = np.asarray(action, dtype=space.dtype).reshape(space.shape)
        observations, rewards, terminations, truncations, _ = self.env.step(chosen)
        terminated = [bool(terminations.get(n, False)) for n in self.names]
        truncated = [bool(truncations.get(n, False)) for n in self.names]
        still = [i for i in self._live() if not (terminated[i] or truncated[i])]
        return (self._rows(observations), [float(rewards.get(n, 0.0)) for n in self.names],
                terminated, truncated, [n in chosen for n in self.names], still)

    def state(self):
        if self._has_state:
            return np.asarray(self.env.state(), dtype=np.float32).ravel().tolist()
        return self._last


def is_parallel_env(env):
    """Whether ``env`` looks like a PettingZoo ``ParallelEnv`` (an object
    with ``possible_agents`` and per-agent space methods, not a Gymnasium
    env), so that importing pettingzoo is not needed to tell."""
    return (not isinstance(env, gym.Env) and hasattr(env, "possible_agents")
            and callable(getattr(env, "observation_space", None))
            and callable(getattr(env, "step", None)))


def register(env, env_id=None):
    """Registers a user's env under a drl id and returns the id.

    ``env`` is a ``gymnasium.Env`` or a PettingZoo ``ParallelEnv`` (each
    copy drl makes beyond the first is a ``copy.deepcopy`` of it), or a
    callable that returns a new one. Its time limit, if any, is its own
    (wrap it in ``TimeLimit``). A ``ParallelEnv`` is registered in its joint
    view, which drl's multi-agent algorithms (``ippo``, ``mappo``,
    ``idqn``, ``maddpg``) train on. Without ``env_id`` the id is
    ``python/<ClassName>-<n>``, the first ``n`` that no env of this process
    has."""
    if isinstance(env, gym.Env) or is_parallel_env(env):
        first, make = env, lambda: copy.deepcopy(env)
        name = type(getattr(env, "unwrapped", env)).__name__
    elif callable(env):
        # Its first env says which kind it makes, and is the first copy.
        first, make = env(), env
        name = getattr(env, "__name__", "env")
    else:
        raise TypeError("env must be a drl id, a gymnasium.Env, a PettingZoo ParallelEnv or a "
                        "callable returning one")
    parallel = is_parallel_env(first)
    pending, spaces = [first], {}

    def factory():
        instance = pending.pop() if pending else make()
        if parallel:
            return _ParallelAdapter(instance)
        made = _Adapter(instance)
        spaces.setdefault("both", (made.observation_space(), made.action_space()))
        return made

    if env_id is None:
        env_id = f"python/{name}-{next(_registered)}"
        while _is_known(env_id):
            env_id = f"python/{name}-{next(_registered)}"
    description = f"the Python {'multi-agent ' if parallel else ''}env {name}"
    if parallel:
        _registered_spaces[env_id] = _drl.register_parallel_env(env_id, factory, None, description)
    else:
        _drl.register_env(env_id, factory, None, description)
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
