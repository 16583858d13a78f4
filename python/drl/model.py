"""Models shaped as Stable-Baselines3's, on drl's runs::

    import drl
    model = drl.PPO("CartPole-v1", seed=1, verbose=1)
    model.learn(50_000)
    model.save("ppo_cartpole")                      # ppo_cartpole.zip
    model = drl.PPO.load("ppo_cartpole")            # in any process, without the env
    actions, _ = model.predict(observations)        # one observation or a batch

``drl.PPO``, ``drl.A2C``, ``drl.DQN``, ``drl.SAC``, ``drl.TD3`` and
``drl.DDPG`` take SB3's arguments; ``drl.Model(algo, env, ...)`` takes any
of drl's algorithms by name (``drl.Model("mappo", "MPE/simple_spread-v3")``).
Every ``learn`` is a run of the ``drl train`` command line in this process
(the Rust work on a compute pool of the model's own, the GIL released),
with its run directory: the model's temporary directory, or
``tensorboard_log/<tb_log_name>_<n>`` with TensorBoard logs when
``tensorboard_log`` is given.
"""

import difflib
import json
import os
import pathlib
import re
import shutil
import tempfile
import weakref
import zipfile
from collections import deque

import numpy as np
import gymnasium as gym

from . import _drl
from .envs import DrlEnv
from .spaces import from_dict, to_dict
from .training import _is_known, _registered_spaces, is_parallel_env, register

_FORMAT = 1
"""The format of a saved model's ``drl_model.json``."""
_META = "drl_model.json"
_POLICIES = ("MlpPolicy", "CnnPolicy")
_DTYPES = {"F32": "<f4", "F64": "<f8", "I64": "<i8", "I32": "<i4", "U8": "u1", "BOOL": "?"}


def _plain(value):
    """A space dict with plain lists and numbers, as JSON holds it."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _resolve_env(env):
    """``(env id, kind, observation space dict, action space dict)`` for a
    drl id, a ``drl.make`` env, a ``gymnasium.Env`` or a callable returning
    one, or a PettingZoo ``ParallelEnv`` (its joint view, for the
    multi-agent algorithms); ``kind`` is ``"drl"`` for drl's own envs,
    ``"python"`` for envs registered from Python (stepped through Python)."""
    if type(env) is DrlEnv and not env._env.options:
        env = env.env_id
    if isinstance(env, str):
        builtin = _drl.env_builtin(env)
        if not builtin and env in _registered_spaces:
            obs, act = _registered_spaces[env]
        else:
            probe = _drl.Env(env)
            obs, act = probe.observation_space, probe.action_space
        return env, ("drl" if builtin else "python"), _plain(obs), _plain(act)
    if isinstance(env, gym.Env) or is_parallel_env(env) or callable(env):
        env_id = register(env)
        obs, act = _registered_spaces[env_id]
        return env_id, "python", _plain(obs), _plain(act)
    raise TypeError(
        f"env must be a drl env id, a gymnasium.Env, a PettingZoo ParallelEnv or a callable "
        f"returning one, not "
        f"{type(env).__name__}")


def _resolve_spaces(env):
    """The ``(observation, action)`` space dicts of an env given for
    evaluation, without registering it; None for what is not one env (a
    callable, a vector env)."""
    if isinstance(env, DrlEnv):
        env = env.env_id
    if isinstance(env, str):
        probe = _drl.Env(env)
        return _plain(probe.observation_space), _plain(probe.action_space)
    if isinstance(env, gym.Env):
        return _plain(to_dict(env.observation_space)), _plain(to_dict(env.action_space))
    return None


def _policy_and_env(policy, env):
    """SB3's ``(policy, env)`` arguments: ``PPO(env)`` or ``PPO("MlpPolicy", env)``."""
    if env is None:
        if isinstance(policy, str) and policy in _POLICIES:
            raise TypeError(f"give the env to train on: {policy!r} is a policy name")
        return policy
    if not (isinstance(policy, str) and policy in _POLICIES):
        raise ValueError(
            f"the policy argument takes {' or '.join(map(repr, _POLICIES))}: drl picks its "
            f"networks from the env (an MLP, or the MinAtar CNN for image observations; "
            f"net_arch sets the widths), got {policy!r}")
    return env


class Logger:
    """The last values a model logged, as SB3's ``model.logger``:
    ``name_to_value`` holds the last update's metrics under SB3's tags
    (``train/policy_gradient_loss``, ``train/loss``, …),
    ``rollout/ep_rew_mean`` and ``rollout/ep_len_mean`` over the last 100
    episodes, ``time/fps``, ``time/total_timesteps``, ``time/episodes``,
    the last evaluation's ``eval/mean_reward``, and whatever ``record``
    added. What ``record`` adds is kept here only: drl's TensorBoard files
    hold the run's own values."""

    def __init__(self, model):
        self._model = model
        self._recorded = {}

    @property
    def name_to_value(self):
        values = dict(self._model._core.logged())
        values.update(self._recorded)
        return values

    def record(self, key, value, exclude=None):
        """Keeps ``value`` under ``key`` in ``name_to_value``."""
        self._recorded[key] = value

    def record_mean(self, key, value, exclude=None):
        """Keeps ``value`` under ``key`` (as ``record``)."""
        self._recorded[key] = value

    def dump(self, step=0):
        """Forgets what ``record`` kept (SB3 writes it out here)."""
        self._recorded.clear()

    def get_dir(self):
        """The run directory of the model's last run, or None."""
        run = self._model.run_dir
        return None if run is None else str(run)


class _Printer:
    """Where a run's lines and progress bar go (``verbose``, ``progress_bar``)."""

    def __init__(self, tqdm):
        self._tqdm = tqdm
        self._bar = None

    def line(self, text):
        if self._bar is not None:
            self._bar.write(text)
        else:
            print(text, flush=True)

    def start(self, total, initial):
        self._bar = self._tqdm(total=total, initial=initial, unit="steps", dynamic_ncols=True)

    def bar(self, step):
        if self._bar is not None:
            self._bar.update(step - self._bar.n)

    def close(self, step):
        if self._bar is not None:
            self._bar.update(step - self._bar.n)
            self._bar.close()
            self._bar = None


def _tqdm():
    """tqdm's bar if tqdm is installed, else None."""
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm


class Model:
    """One of drl's algorithms as an SB3 model: ``Model(algo, env, ...)``,
    with the arguments of ``drl.PPO`` after the algorithm's name.

    ``env`` is a drl env id (``"CartPole-v1"``, stepped in Rust), a
    ``gymnasium.Env`` or a callable returning one (stepped through Python;
    the saved model loads without it). ``seed`` (random when None) seeds the
    networks and envs; ``verbose`` 0 prints nothing, 1 the first, progress
    and last lines of each ``learn`` and its evaluations, 2 also each
    update's metrics. ``tensorboard_log`` keeps each run's directory (CSV
    logs, checkpoints, TensorBoard files) under it. Keyword arguments are
    drl's hyperparameters (``drl algos --defaults ALGO``), typed as the
    algorithm's config takes them (an unknown name or a bad value is a
    ``ValueError`` naming it); on an env with an rl-zoo preset they start
    from it, as ``drl train`` does. ``policy_kwargs`` adds more
    (``net_arch``); ``threads`` sizes the model's compute pool (all cores
    when None). ``device`` takes only ``"auto"`` or ``"cpu"``.
    """

    _algo = None
    _name = None

    def __init__(self, algo, env, seed=None, verbose=0, tensorboard_log=None, policy_kwargs=None,
                 device="auto", threads=None, **hyperparameters):
        if verbose not in (0, 1, 2):
            raise ValueError(f"verbose is 0, 1 or 2, not {verbose!r}")
        if device not in ("auto", "cpu"):
            raise ValueError(f"drl runs on the CPU: device must be 'auto' or 'cpu', not {device!r}")
        for key, value in (policy_kwargs or {}).items():
            if key in hyperparameters:
                raise ValueError(f"{key} is given both as a keyword and in policy_kwargs")
            hyperparameters[key] = value
        if seed is None:
            seed = int.from_bytes(os.urandom(4), "little")
        env_id, kind, obs, act = _resolve_env(env)
        self._open(verbose, tensorboard_log, threads)
        self._core = _drl.Model(str(algo), env_id, int(seed), hyperparameters, self._scratch,
                                threads)
        self._described(kind, obs, act, missing=False)
        self.env = env

    # -- set up --------------------------------------------------------

    def _open(self, verbose, tensorboard_log, threads):
        self.verbose = verbose
        self.tensorboard_log = None if tensorboard_log is None else os.path.abspath(
            tensorboard_log)
        self._threads = threads
        self._scratch = tempfile.mkdtemp(prefix="drl-model-")
        self._finalizer = weakref.finalize(self, shutil.rmtree, self._scratch, True)
        self._runs = 0
        self._logger = Logger(self)

    def _described(self, kind, obs, act, missing):
        self._env_kind = kind
        self._spaces = (obs, act)
        self._env_missing = missing
        self.observation_space = from_dict(obs)
        self.action_space = from_dict(act)

    # -- what it is ----------------------------------------------------

    @property
    def algo(self):
        """The algorithm's name, as ``drl train`` takes it."""
        return self._core.algo

    @property
    def env_id(self):
        """The drl env id it trains on."""
        return self._core.env

    @property
    def seed(self):
        """The seed of its first run."""
        return self._core.seed

    @property
    def hyperparameters(self):
        """Every hyperparameter, resolved (the typed config as a dict)."""
        return self._core.hyperparameters

    @property
    def preset(self):
        """The rl-zoo preset its config started from, or None."""
        return self._core.preset

    @property
    def n_envs(self):
        """The parallel envs it trains on (SB3's ``n_envs``)."""
        return int(self.hyperparameters.get("num_envs", 1))

    @property
    def num_timesteps(self):
        """Env steps trained so far (live while it learns)."""
        return self._core.num_timesteps

    @property
    def logger(self):
        """The last logged values (``logger.name_to_value``)."""
        return self._logger

    @property
    def ep_info_buffer(self):
        """The last 100 training episodes, ``{"r": return, "l": length,
        "t": seconds}`` each, oldest first."""
        return deque(({"r": r, "l": l, "t": t} for r, l, t in self._core.episodes()),
                     maxlen=100)

    @property
    def run_dir(self):
        """The run directory of the last ``learn`` (or of the loaded
        model): its ``metrics.csv``, ``losses.csv``, checkpoint."""
        run = self._core.run_dir()
        return None if run is None else pathlib.Path(run)

    def get_env(self):
        """The env given to the model (an id, an env or a callable), or None
        for a model loaded without one."""
        return self.env

    def __repr__(self):
        return f"<drl {self.algo} on {self.env_id}, {self.num_timesteps} steps>"

    # -- training ------------------------------------------------------

    def _next_run_dir(self, tb_log_name):
        if self.tensorboard_log is None:
            self._runs += 1
            return pathlib.Path(self._scratch) / f"run-{self._runs}"
        root = pathlib.Path(self.tensorboard_log)
        pattern = re.compile(rf"^{re.escape(tb_log_name)}_(\d+)$")
        taken = [int(m.group(1)) for p in (root.iterdir() if root.is_dir() else [])
                 if (m := pattern.match(p.name))]
        return root / f"{tb_log_name}_{max(taken, default=0) + 1}"

    def learn(self, total_timesteps, callback=None, log_interval=None, tb_log_name=None,
              reset_num_timesteps=True, progress_bar=False):
        """Trains ``total_timesteps`` env steps (rounded up to whole
        rollouts) and returns the model.

        ``reset_num_timesteps=True`` starts a fresh run from the model's
        current policy (its step count back at 0, schedules over this
        run); ``False`` continues the last run where it stopped, as if it
        had not: ``learn(a)`` then ``learn(b, reset_num_timesteps=False)``
        gives the numbers of ``learn(a + b)`` when the schedules do not
        depend on the run's length (constant, or ``total_timesteps`` given
        as a hyperparameter). ``callback`` is a ``drl.callbacks`` callback,
        a list of them, or a function ``f(locals, globals) -> bool``; a
        Python callback costs one GIL acquisition per vector step, none
        when absent. ``progress_bar`` shows tqdm's bar (if tqdm is
        installed, else the progress line at every tenth of the run).
        ``log_interval`` is accepted for SB3's scripts: drl's lines come at
        every tenth of the run. Ctrl-C stops the run after a final
        checkpoint and raises ``KeyboardInterrupt``; the model is then at
        that checkpoint.
        """
        from .callbacks import _as_callback, CheckpointCallback, EvalCallback

        if self._env_missing:
            raise ValueError(
                f"this model was loaded without its env ({self.env_id}): load it with "
                f"env= to train it")
        steps = int(total_timesteps)
        if steps < 1:
            raise ValueError(f"total_timesteps must be at least 1, got {total_timesteps}")
        root = _as_callback(callback)
        evals = [c for c in root._drl_tree() if isinstance(c, EvalCallback)] if root else []
        saves = [c for c in root._drl_tree() if isinstance(c, CheckpointCallback)] if root else []
        if len(evals) > 1:
            raise ValueError("a run evaluates on one schedule: give one EvalCallback")
        n_envs = self.n_envs
        eval_every = evals[0].eval_freq * n_envs if evals else 0
        eval_episodes = evals[0].n_eval_episodes if evals else 10
        checkpoint_every = min((c.save_freq * n_envs for c in saves), default=None)
        per_step = checkpoints = False
        if root is not None:
            root.init_callback(self)
            per_step, checkpoints = root._drl_needs()
        tqdm = _tqdm() if progress_bar else None
        previous = self.run_dir
        fresh = self._next_run_dir(tb_log_name or self._name or self.algo)
        try:
            _, _, run = self._core.learn(
                steps, bool(reset_num_timesteps), str(fresh), checkpoint_every, eval_every,
                eval_episodes, self.tensorboard_log is not None, root, per_step, checkpoints,
                _Printer(tqdm), self.verbose,
                self.verbose >= 1 or (bool(progress_bar) and tqdm is None), tqdm is not None)
        finally:
            current = self.run_dir
            if (previous is not None and current != previous
                    and previous.parent == pathlib.Path(self._scratch)):
                shutil.rmtree(previous, ignore_errors=True)
        return self

    # -- acting --------------------------------------------------------

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """The policy's action for one observation, or actions for a batch
        (``[n, *observation_shape]``): ``(actions, state)`` as SB3's
        ``predict`` (``state`` is returned as given: drl's policies keep no
        recurrent state). ``deterministic=False`` draws the actions from the
        policy as it explores (training is unaffected); ``episode_start``
        marks, per observation, the first of an episode. Box actions are
        clipped to the action space, as SB3 does."""
        if isinstance(self.observation_space, gym.spaces.Discrete):
            # drl's learners read a discrete observation one-hot.
            states = np.asarray(observation, dtype=np.int64)
            obs = np.eye(self.observation_space.n, dtype=np.float32)[states - self.observation_space.start]
            shape = (int(self.observation_space.n),)
        else:
            obs = np.asarray(observation, dtype=np.float32)
            shape = self.observation_space.shape
        if obs.shape == shape:
            single, batch = True, obs.reshape(1, -1)
        elif obs.ndim == len(shape) + 1 and obs.shape[1:] == shape:
            single, batch = False, obs.reshape(obs.shape[0], -1)
        else:
            raise ValueError(
                f"an observation of shape {obs.shape} is neither one of the observation "
                f"space's {shape} nor a batch of them")
        starts = None
        if episode_start is not None:
            starts = [bool(s) for s in np.asarray(episode_start).reshape(-1)]
        actions = self._core.predict(np.ascontiguousarray(batch), starts, bool(deterministic))
        space = self.action_space
        if isinstance(space, gym.spaces.Box):
            actions = np.clip(actions.reshape((-1, *space.shape)), space.low, space.high)
        elif isinstance(space, gym.spaces.MultiDiscrete):
            actions = actions.reshape((-1, *space.shape))
        if single:
            actions = actions.squeeze(axis=0)
        return actions, state

    # -- parameters ----------------------------------------------------

    def get_parameters(self):
        """Every network parameter (a tabular agent's tables), by its
        checkpoint name (a PyTorch ``state_dict``'s: ``actor.0.weight``), as
        numpy arrays. The optimizer's state stays inside the model (``save``
        keeps it)."""
        return {name: np.frombuffer(data, dtype=_DTYPES[dtype]).reshape(shape).copy()
                for name, dtype, shape, data in self._core.parameters()}

    def set_parameters(self, load_path_or_dict, exact_match=True, device="auto"):
        """Sets parameters from a dict of arrays (``get_parameters``' names)
        or from a saved model's file; with ``exact_match`` every parameter
        must be given. A name the model lacks, a wrong shape, a NaN or an
        infinity is a ``ValueError``, and nothing changes."""
        if isinstance(load_path_or_dict, (str, os.PathLike)):
            params = _saved_parameters(load_path_or_dict, self._scratch)
        else:
            params = dict(load_path_or_dict)
        current = {name: (dtype, tuple(shape))
                   for name, dtype, shape, _ in self._core.parameters()}
        values = []
        for name, value in params.items():
            if name not in current:
                near = difflib.get_close_matches(str(name), list(current), n=1)
                hint = f" (did you mean {near[0]}?)" if near else ""
                raise ValueError(f"the model has no parameter named {name!r}{hint}")
            dtype, shape = current[name]
            array = np.asarray(value)
            if array.shape != shape:
                raise ValueError(f"{name}: shape {array.shape}, the model's is {shape}")
            array = np.ascontiguousarray(array, dtype=_DTYPES[dtype])
            if array.dtype.kind == "f" and not np.isfinite(array).all():
                raise ValueError(f"{name}: every value must be finite")
            values.append((name, array.tobytes()))
        if exact_match:
            missing = sorted(set(current) - set(params))
            if missing:
                raise ValueError(
                    f"exact_match: the parameters {', '.join(missing)} are missing "
                    f"(pass exact_match=False to set only some)")
        self._core.set_parameters(values, bool(exact_match))

    # -- saving and loading --------------------------------------------

    def _metadata(self, num_timesteps):
        obs, act = self._spaces
        return {"format": _FORMAT, "algo": self.algo, "env": self.env_id,
                "env_kind": self._env_kind, "observation_space": obs, "action_space": act,
                "num_timesteps": int(num_timesteps), "seed": self.seed}

    def _write_zip(self, path, folder, files, num_timesteps):
        """Zips ``files`` of ``folder`` and the model's description into
        ``path`` (written whole, then renamed into place)."""
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        part = path.with_name(f".{path.name}.{os.getpid()}.part")
        with zipfile.ZipFile(part, "w") as zf:
            for name in files:
                method = zipfile.ZIP_DEFLATED if name.endswith(".toml") else zipfile.ZIP_STORED
                zf.write(pathlib.Path(folder) / name, name, compress_type=method)
            zf.writestr(_META, json.dumps(self._metadata(num_timesteps), indent=1))
        os.replace(part, path)
        return path

    def _zip_checkpoint(self, checkpoint, path, num_timesteps):
        """Zips the run's checkpoint file ``checkpoint`` (with the files it
        names and the run's config) into ``path``: what EvalCallback and
        CheckpointCallback save during training."""
        checkpoint = pathlib.Path(checkpoint)
        files = ["config.toml", checkpoint.name, *_drl.checkpoint_files(str(checkpoint))]
        return self._write_zip(path, checkpoint.parent, files, num_timesteps)

    def save(self, path, exclude=None, include=None):
        """Saves the model to ``path`` (``.zip`` added when it has no
        suffix, as SB3 does): the checkpoint (networks, optimizer state,
        counters, normalisation statistics, the run state and replay buffer
        for continuing exactly), the resolved config, and the env's spaces,
        so that ``load`` rebuilds it in any process, without the env."""
        path = pathlib.Path(path)
        if path.suffix == "":
            path = path.with_suffix(".zip")
        stage = tempfile.mkdtemp(prefix="save-", dir=self._scratch)
        try:
            files = self._core.save(stage)
            return self._write_zip(path, stage, files, self.num_timesteps)
        finally:
            shutil.rmtree(stage, ignore_errors=True)

    def set_env(self, env, force_reset=True):
        """Trains on ``env`` from now on (an env with the model's spaces:
        the env itself, a callable, or a drl id); the policy, optimizer
        state and step count go on."""
        stage = tempfile.mkdtemp(prefix="set-env-", dir=self._scratch)
        other = type(self).load(self.save(pathlib.Path(stage) / "model.zip"), env=env,
                                verbose=self.verbose, tensorboard_log=self.tensorboard_log,
                                threads=self._threads)
        # This model becomes the loaded one, its temporary directory too.
        other._finalizer.detach()
        self._finalizer()
        self._core, self._scratch, self._runs = other._core, other._scratch, other._runs
        self._finalizer = weakref.finalize(self, shutil.rmtree, self._scratch, True)
        self._described(other._env_kind, *other._spaces, missing=other._env_missing)
        self.env = env

    @classmethod
    def load(cls, path, env=None, device="auto", custom_objects=None, print_system_info=False,
             force_reset=True, verbose=0, tensorboard_log=None, threads=None,
             **hyperparameters):
        """The model saved at ``path`` (``path.zip`` too). Without ``env``
        it predicts (and evaluates and trains on drl's own envs); a model of
        a Python env is given ``env`` (the env, a callable, or an id with
        the same spaces) to train again. Keyword arguments are
        hyperparameters laid over the saved ones for the runs it makes from
        now on (``learning_rate=1e-4``), checked as the constructor's."""
        if custom_objects:
            raise ValueError("drl takes new hyperparameters as keyword arguments of load, "
                             "not custom_objects")
        if device not in ("auto", "cpu"):
            raise ValueError(f"drl runs on the CPU: device must be 'auto' or 'cpu', not {device!r}")
        path = pathlib.Path(path)
        if not path.exists() and path.with_name(path.name + ".zip").exists():
            path = path.with_name(path.name + ".zip")
        meta, members = _read_saved(path)
        if cls._algo is not None and meta["algo"] != cls._algo:
            raise ValueError(
                f"{path} holds a {meta['algo']} model, not {cls._algo}: load it with "
                f"drl.Model.load")
        model = cls.__new__(cls)
        model._open(verbose, tensorboard_log, threads)
        run_dir = pathlib.Path(model._scratch) / "loaded"
        run_dir.mkdir()
        with zipfile.ZipFile(path) as zf:
            for name in members:
                target = run_dir / name
                with zf.open(name) as src, open(target, "wb") as dst:
                    shutil.copyfileobj(src, dst)
        obs, act = meta["observation_space"], meta["action_space"]
        saved_id, kind, missing = meta["env"], meta["env_kind"], False
        if env is not None:
            env_id, kind, env_obs, env_act = _resolve_env(env)
            if (env_obs, env_act) != (obs, act):
                raise ValueError(
                    f"the env given has other spaces than the model's: observations "
                    f"{from_dict(env_obs)} and actions {from_dict(env_act)}, the model's "
                    f"{from_dict(obs)} and {from_dict(act)}")
        elif kind == "drl":
            env_id = saved_id
        elif saved_id in _registered_spaces and _registered_spaces[saved_id] == (obs, act):
            env_id = saved_id
        else:
            env_id, n = saved_id, 1
            while _is_known(env_id):
                n += 1
                env_id = f"{saved_id}-saved{n}"
            _drl.register_saved_spaces(env_id, obs, act)
            missing = True
        model._core = _drl.Model.load(str(run_dir), model._scratch, env_id, threads,
                                      hyperparameters)
        model._described(kind, obs, act, missing)
        model.env = env
        return model


def _read_saved(path):
    """A saved model's description and the names of its other files."""
    try:
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
            if _META not in names:
                raise ValueError(f"{path} is not a saved drl model (it has no {_META})")
            meta = json.loads(zf.read(_META))
    except zipfile.BadZipFile as e:
        raise ValueError(f"{path} is not a saved drl model: {e}") from None
    except FileNotFoundError:
        raise FileNotFoundError(f"no saved model at {path}") from None
    if meta.get("format") != _FORMAT:
        raise ValueError(f"{path} is a saved model of format {meta.get('format')}; this drl "
                         f"reads format {_FORMAT}")
    members = [n for n in names if n != _META]
    for name in members:
        if "/" in name or "\\" in name or name.startswith("."):
            raise ValueError(f"{path} holds a file named {name!r}, which no saved model has")
    return meta, members


def _saved_parameters(path, scratch):
    """The parameters of the model saved at ``path``, as arrays."""
    path = pathlib.Path(path)
    if not path.exists() and path.with_name(path.name + ".zip").exists():
        path = path.with_name(path.name + ".zip")
    _read_saved(path)
    stage = tempfile.mkdtemp(prefix="params-", dir=scratch)
    try:
        with zipfile.ZipFile(path) as zf:
            zf.extract("checkpoint.safetensors", stage)
        tensors = _drl.read_parameters(os.path.join(stage, "checkpoint.safetensors"))
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {name: np.frombuffer(data, dtype=_DTYPES[dtype]).reshape(shape).copy()
            for name, dtype, shape, data in tensors}


class _Algorithm(Model):
    """A model of one algorithm, constructed as SB3's: ``PPO(env, ...)`` or
    ``PPO("MlpPolicy", env, ...)``."""

    def __init__(self, policy=None, env=None, seed=None, verbose=0, tensorboard_log=None,
                 policy_kwargs=None, device="auto", threads=None, **hyperparameters):
        super().__init__(self._algo, _policy_and_env(policy, env), seed=seed, verbose=verbose,
                         tensorboard_log=tensorboard_log, policy_kwargs=policy_kwargs,
                         device=device, threads=threads, **hyperparameters)


class PPO(_Algorithm):
    """PPO (Schulman et al. 2017) as an SB3 model; see ``drl.Model`` and
    ``drl algos --defaults ppo``."""

    _algo, _name = "ppo", "PPO"


class A2C(_Algorithm):
    """A2C (Mnih et al. 2016) as an SB3 model; see ``drl.Model``."""

    _algo, _name = "a2c", "A2C"


class DQN(_Algorithm):
    """DQN (Mnih et al. 2015) as an SB3 model; see ``drl.Model``."""

    _algo, _name = "dqn", "DQN"


class SAC(_Algorithm):
    """SAC (Haarnoja et al. 2018) as an SB3 model; see ``drl.Model``."""

    _algo, _name = "sac", "SAC"


class TD3(_Algorithm):
    """TD3 (Fujimoto et al. 2018) as an SB3 model; see ``drl.Model``."""

    _algo, _name = "td3", "TD3"


class DDPG(_Algorithm):
    """DDPG (Lillicrap et al. 2016) as an SB3 model; see ``drl.Model``."""

    _algo, _name = "ddpg", "DDPG"
