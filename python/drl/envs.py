"""drl's envs as ``gymnasium.Env`` and ``gymnasium.vector.VectorEnv``."""

import threading

import numpy as np
import gymnasium as gym
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _drl
from .spaces import from_dict


def _options(kwargs):
    """Gymnasium keyword arguments as the text pairs drl's ``make_with`` takes."""
    def text(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        return str(v)

    return [(k, text(v)) for k, v in kwargs.items()]


class _OwnThread:
    """An env of drl's lives on the thread that made it (Rust's envs move
    between threads but are not shared): another thread using it gets a
    clear ``RuntimeError``, not a Rust panic."""

    def _own_thread(self):
        self._thread = threading.get_ident()

    def _check_thread(self):
        if threading.get_ident() != self._thread:
            raise RuntimeError(
                f"{self!r} is used from another thread than the one that made it; "
                "make one env per thread (drl.make / drl.make_vec in that thread)")


class DrlEnv(_OwnThread, gym.Env):
    """One of drl's registered envs, stepped in Rust (``drl.make``).

    Observations are float32 arrays of the observation space's shape;
    ``reset(seed=s)`` seeds the env's generator as Gymnasium's
    ``PCG64(SeedSequence(s))``, so an exact port gives the observations
    ``gymnasium.make(id)`` gives for the same seed and actions.
    ``render_mode="rgb_array"`` draws the state with drl's pictures.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, env_id, render_mode=None, **kwargs):
        self._own_thread()
        self._env = _drl.Env(env_id, _options(kwargs))
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        if render_mode == "rgb_array" and not self._env.can_render:
            raise ValueError(f"{env_id} has no picture")
        self.render_mode = render_mode
        self.env_id = env_id
        self.observation_space = from_dict(self._env.observation_space)
        self.action_space = from_dict(self._env.action_space)
        self.max_episode_steps = self._env.max_episode_steps
        self._discrete_obs = isinstance(self.observation_space, gym.spaces.Discrete)

    def _observation(self, obs):
        # A Discrete observation is an int, as Gymnasium's toy-text envs give.
        return int(obs) if self._discrete_obs else obs

    def reset(self, *, seed=None, options=None):
        self._check_thread()
        super().reset(seed=seed)
        return self._observation(self._env.reset(seed)), {}

    def step(self, action):
        self._check_thread()
        obs, reward, terminated, truncated = self._env.step(action)
        return self._observation(obs), reward, terminated, truncated, {}

    def render(self):
        self._check_thread()
        if self.render_mode == "rgb_array":
            return self._env.render()
        return None

    def __repr__(self):
        return f"<DrlEnv {self.env_id}>"


class DrlVectorEnv(_OwnThread, VectorEnv):
    """``num_envs`` of drl's envs as one batch (``drl.make_vec``).

    Rust writes each step's batch into numpy arrays in place (no per-env
    Python objects); with ``copy=False`` those very arrays are returned,
    to be read before the next step, with ``copy=True`` (Gymnasium's
    default) copies of them. ``autoreset_mode`` is Gymnasium 1.x's:
    ``NEXT_STEP`` (default), ``SAME_STEP`` (``infos["final_obs"]`` and
    ``infos["_final_obs"]`` hold the last observations) or ``DISABLED``
    (``reset(options={"reset_mask": mask})``). ``render_mode="rgb_array"``
    makes ``render()`` draw every env.
    """

    def __init__(self, env_id, num_envs, autoreset_mode=AutoresetMode.NEXT_STEP, copy=True,
                 parallel=None, render_mode=None, **kwargs):
        mode = AutoresetMode(autoreset_mode)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        names = {AutoresetMode.NEXT_STEP: "next_step", AutoresetMode.SAME_STEP: "same_step",
                 AutoresetMode.DISABLED: "disabled"}
        self._own_thread()
        self._env = _drl.VecEnv(env_id, int(num_envs), names[mode], _options(kwargs), parallel)
        self.env_id = env_id
        self.num_envs = int(num_envs)
        self.copy = copy
        if render_mode == "rgb_array" and not self._env.can_render:
            raise ValueError(f"{env_id} cannot be drawn: render_mode must be None")
        self.metadata = {"autoreset_mode": mode, "render_modes": ["rgb_array"]}
        self.render_mode = render_mode
        self.single_observation_space = from_dict(self._env.single_observation_space)
        self.single_action_space = from_dict(self._env.single_action_space)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._discrete = isinstance(self.single_action_space, gym.spaces.Discrete)
        self._empty = {}

    def _out(self, array):
        return array.copy() if self.copy else array

    def _obs(self, array):
        # Discrete observations are integers, as Gymnasium batches them.
        if isinstance(self.single_observation_space, gym.spaces.Discrete):
            return array.astype(np.int64)
        return self._out(array)

    def reset(self, *, seed=None, options=None):
        self._check_thread()
        seeds = None
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(f"{len(seed)} seeds for {self.num_envs} envs")
            seeds, seed = list(seed), None
        mask = None
        if options and "reset_mask" in options:
            mask = [bool(m) for m in np.asarray(options["reset_mask"]).ravel()]
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)
        obs = self._env.reset(seed, seeds, mask)
        return self._obs(obs), {}

    def step(self, actions):
        self._check_thread()
        if self._discrete:
            actions = np.ascontiguousarray(actions, dtype=np.int64).reshape(self.num_envs)
            out = self._env.step_discrete(actions)
        else:
            actions = np.ascontiguousarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
            out = self._env.step_continuous(actions)
        obs, rewards, terminated, truncated, final_obs, final_mask = out
        infos = self._empty
        if final_mask.any():
            infos = {"final_obs": final_obs.copy(), "_final_obs": final_mask.copy()}
        return (self._obs(obs), self._out(rewards), self._out(terminated),
                self._out(truncated), infos)

    def render(self):
        """With ``render_mode="rgb_array"``, each env's picture of its
        current state (a tuple of ``[height, width, 3]`` uint8 arrays, as
        Gymnasium's vector envs); None otherwise."""
        self._check_thread()
        if self.render_mode != "rgb_array":
            return None
        return tuple(self._env.render(i) for i in range(self.num_envs))

    def __repr__(self):
        return f"<DrlVectorEnv {self.env_id} x{self.num_envs}>"


def gymnasium_id(env_id):
    """The id under which Gymnasium knows drl's env ``env_id``: in the
    ``drl`` namespace, a ``/`` of drl's id as ``-`` (``drl/CartPole-v1``,
    ``drl/MinAtar-Breakout-v1``)."""
    return "drl/" + env_id.replace("/", "-")


def register_with_gymnasium():
    """Registers every single-agent env of drl with Gymnasium under
    :func:`gymnasium_id`, so that ``gym.make("drl/CartPole-v1")``,
    ``gym.make_vec`` and the tools built on them (rl-zoo, SB3's
    ``make_vec_env``) find them. Each spec names the env's time limit and
    reward threshold; drl's time limit is inside the env, so Gymnasium's
    ``TimeLimit`` (which ``make`` adds for the spec's ``max_episode_steps``)
    cuts at the same step. Called when ``drl`` is imported; the multi-agent
    envs are PettingZoo's (``drl.pettingzoo``)."""
    for env_id in _drl.env_ids():
        if env_id.startswith("MPE/") or not _drl.env_builtin(env_id):
            continue
        name = gymnasium_id(env_id)
        if name not in gym.registry:
            max_episode_steps, reward_threshold = _drl.env_limits(env_id)
            gym.register(name, entry_point=DrlEnv, kwargs={"env_id": env_id},
                         max_episode_steps=max_episode_steps,
                         reward_threshold=reward_threshold, disable_env_checker=True)


def make(env_id, render_mode=None, **kwargs):
    """The drl env ``env_id`` as a ``gymnasium.Env`` (``drl.env_ids()`` lists them)."""
    return DrlEnv(env_id, render_mode=render_mode, **kwargs)


def make_vec(env_id, num_envs, autoreset_mode=AutoresetMode.NEXT_STEP, copy=True, **kwargs):
    """``num_envs`` drl envs as a ``gymnasium.vector.VectorEnv``."""
    return DrlVectorEnv(env_id, num_envs, autoreset_mode=autoreset_mode, copy=copy, **kwargs)
