"""Callbacks as Stable-Baselines3's (``stable_baselines3.common.callbacks``),
driven by the events of drl's runs.

A ``BaseCallback`` subclass overrides what it needs: ``_on_training_start``,
``_on_rollout_start``, ``_on_step`` (called once per vector step; a false
answer stops the run after that step, with a final checkpoint),
``_on_rollout_end`` (each time the run reports its updates: every 100 env
steps, or once per rollout of an on-policy learner whose rollouts are
longer; ``self.locals["metrics"]`` holds the report, under SB3's tags) and
``_on_training_end``. It sees
``self.model``, ``self.num_timesteps``, ``self.n_calls`` and
``self.locals["infos"]``: the infos of the episodes that ended in the
current step, each ``{"episode": {"r": return, "l": length, "t": seconds}}``
as SB3's ``Monitor`` writes it (one entry per finished episode, not one per
env).

``EvalCallback`` and ``CheckpointCallback`` are drl's evaluation and
checkpoints themselves: the run evaluates its greedy policy on an env of
its own every ``eval_freq`` vector steps, and the files these callbacks
save are copies of the run's own checkpoints (a saved model, which
``drl.PPO.load`` reads). Neither needs a Python call per step, so a run
given only these pays the GIL only at evaluations and checkpoints.
"""

import os

import numpy as np

__all__ = ["BaseCallback", "CallbackList", "CheckpointCallback", "ConvertCallback",
           "EvalCallback", "EventCallback", "EveryNTimesteps", "StopTrainingOnMaxEpisodes",
           "StopTrainingOnNoModelImprovement", "StopTrainingOnRewardThreshold"]


def _episode_infos(infos):
    """The Monitor-style infos of the episodes a run reported."""
    if not infos:
        return []
    return [{"episode": {"r": r, "l": l, "t": t}} for r, l, t in infos]


class BaseCallback:
    """The base of every callback (SB3's ``BaseCallback``)."""

    def __init__(self, verbose=0):
        self.verbose = verbose
        self.model = None
        self.n_calls = 0
        self.num_timesteps = 0
        self.locals = {}
        self.globals = {}
        self.parent = None

    @property
    def training_env(self):
        """The env the model was given."""
        return None if self.model is None else self.model.get_env()

    @property
    def logger(self):
        """The model's logger."""
        return self.model.logger

    # -- SB3's interface ---------------------------------------------------

    def init_callback(self, model):
        """Binds the callback to ``model`` (at the start of ``learn``)."""
        self.model = model
        self._init_callback()

    def _init_callback(self):
        pass

    def on_training_start(self, locals_, globals_):
        """Called when a run starts: ``locals_`` becomes ``self.locals``."""
        self.locals = locals_
        self.globals = globals_
        self.num_timesteps = self.model.num_timesteps
        self._on_training_start()

    def _on_training_start(self):
        pass

    def on_rollout_start(self):
        """Called when a run starts and after each rollout's end."""
        self._on_rollout_start()

    def _on_rollout_start(self):
        pass

    def on_step(self):
        """Called once per vector step; False stops the run."""
        self.n_calls += 1
        self.num_timesteps = self.model.num_timesteps
        return self._on_step()

    def _on_step(self):
        return True

    def on_rollout_end(self):
        """Called at each report of the run's updates."""
        self._on_rollout_end()

    def _on_rollout_end(self):
        pass

    def on_training_end(self):
        """Called when the run ends (after its final checkpoint)."""
        self._on_training_end()

    def _on_training_end(self):
        pass

    def update_locals(self, locals_):
        """Adds ``locals_`` to ``self.locals`` and the children's."""
        self.locals.update(locals_)
        self.update_child_locals(locals_)

    def update_child_locals(self, locals_):
        """Adds ``locals_`` to the children's ``locals``."""

    # -- what the run calls on the root of the tree ------------------------

    def _drl_tree(self):
        """This callback and every one it calls."""
        return [self]

    def _drl_per_step(self):
        """Whether it acts on every step or rollout (then the run calls
        Python at each)."""
        kind = type(self)
        return (kind._on_step is not BaseCallback._on_step
                or kind._on_rollout_start is not BaseCallback._on_rollout_start
                or kind._on_rollout_end is not BaseCallback._on_rollout_end)

    def _drl_needs(self):
        """``(per_step, checkpoints)``: whether it acts on every step or
        rollout, and on checkpoints."""
        return self._drl_per_step(), False

    def _drl_training_start(self, info):
        self.on_training_start({"total_timesteps": info["total_timesteps"],
                                "run_dir": info["run_dir"], "infos": [],
                                "callback": self}, {})
        self.on_rollout_start()

    def _drl_step(self, num_timesteps, infos):
        self.locals["infos"] = _episode_infos(infos)
        return self.on_step()

    def _drl_rollout_end(self, num_timesteps, metrics):
        self.locals["metrics"] = metrics
        self.on_rollout_end()
        self.on_rollout_start()
        return True

    def _drl_evaluation(self, num_timesteps, returns, mean, std, mean_length):
        return True

    def _drl_checkpoint(self, num_timesteps, path):
        pass

    def _drl_training_end(self, reason):
        self.on_training_end()


class CallbackList(BaseCallback):
    """Several callbacks, each seeing every event in order (SB3's)."""

    def __init__(self, callbacks):
        super().__init__()
        self.callbacks = [_as_callback(c) for c in callbacks]

    def _init_callback(self):
        for callback in self.callbacks:
            callback.init_callback(self.model)

    def _on_training_start(self):
        for callback in self.callbacks:
            callback.on_training_start(self.locals, self.globals)

    def _on_rollout_start(self):
        for callback in self.callbacks:
            callback.on_rollout_start()

    def _on_step(self):
        go_on = True
        for callback in self.callbacks:
            go_on = bool(callback.on_step()) and go_on
        return go_on

    def _on_rollout_end(self):
        for callback in self.callbacks:
            callback.on_rollout_end()

    def _on_training_end(self):
        for callback in self.callbacks:
            callback.on_training_end()

    def update_child_locals(self, locals_):
        for callback in self.callbacks:
            callback.update_locals(locals_)

    def _drl_tree(self):
        return [self] + [c for callback in self.callbacks for c in callback._drl_tree()]

    def _drl_needs(self):
        needs = [callback._drl_needs() for callback in self.callbacks]
        return any(n[0] for n in needs), any(n[1] for n in needs)

    def _drl_evaluation(self, num_timesteps, returns, mean, std, mean_length):
        go_on = True
        for callback in self.callbacks:
            answer = callback._drl_evaluation(num_timesteps, returns, mean, std, mean_length)
            go_on = bool(answer) and go_on
        return go_on

    def _drl_checkpoint(self, num_timesteps, path):
        for callback in self.callbacks:
            callback._drl_checkpoint(num_timesteps, path)


class ConvertCallback(BaseCallback):
    """A function ``f(locals, globals) -> bool`` as a callback, called every
    step (SB3's); None answers continue."""

    def __init__(self, callback, verbose=0):
        super().__init__(verbose)
        self.callback = callback

    def _on_step(self):
        if self.callback is None:
            return True
        answer = self.callback(self.locals, self.globals)
        return True if answer is None else bool(answer)


class EventCallback(BaseCallback):
    """A callback that calls another on its events (SB3's): the child's
    ``parent`` is this one."""

    def __init__(self, callback=None, verbose=0):
        super().__init__(verbose)
        self.callback = callback
        if callback is not None:
            callback.parent = self

    def init_callback(self, model):
        super().init_callback(model)
        if self.callback is not None:
            self.callback.init_callback(self.model)

    def _on_training_start(self):
        if self.callback is not None:
            self.callback.on_training_start(self.locals, self.globals)

    def _on_event(self):
        if self.callback is not None:
            return self.callback.on_step()
        return True

    def update_child_locals(self, locals_):
        if self.callback is not None:
            self.callback.update_locals(locals_)


class EveryNTimesteps(EventCallback):
    """Calls its callback once every ``n_steps`` env steps (SB3's)."""

    def __init__(self, n_steps, callback):
        super().__init__(callback)
        self.n_steps = int(n_steps)
        self.last_time_trigger = 0

    def _on_step(self):
        if self.num_timesteps - self.last_time_trigger >= self.n_steps:
            self.last_time_trigger = self.num_timesteps
            return self._on_event()
        return True


class StopTrainingOnMaxEpisodes(BaseCallback):
    """Stops the run once ``max_episodes`` episodes have ended in it,
    counted over all envs (SB3 counts per env: ``max_episodes × n_envs``
    there is ``max_episodes`` here)."""

    def __init__(self, max_episodes, verbose=0):
        super().__init__(verbose)
        self.max_episodes = int(max_episodes)
        self.n_episodes = 0

    def _on_step(self):
        self.n_episodes += len(self.locals.get("infos", ()))
        go_on = self.n_episodes < self.max_episodes
        if not go_on and self.verbose >= 1:
            print(f"Stopping training with a total of {self.num_timesteps} steps because the "
                  f"{self.max_episodes} episodes were reached")
        return go_on


class StopTrainingOnRewardThreshold(BaseCallback):
    """Stops the run once its parent ``EvalCallback``'s best mean reward
    reaches ``reward_threshold`` (SB3's; give it as
    ``EvalCallback(callback_on_new_best=...)``)."""

    def __init__(self, reward_threshold, verbose=0):
        super().__init__(verbose)
        self.reward_threshold = reward_threshold

    def _init_callback(self):
        if self.parent is None:
            raise ValueError("StopTrainingOnRewardThreshold is used as an EvalCallback's "
                             "callback_on_new_best")

    def _on_step(self):
        go_on = bool(self.parent.best_mean_reward < self.reward_threshold)
        if not go_on and self.verbose >= 1:
            print(f"Stopping training because the mean reward "
                  f"{self.parent.best_mean_reward:.2f} is above the threshold "
                  f"{self.reward_threshold}")
        return go_on

    def _drl_needs(self):
        return False, False


class StopTrainingOnNoModelImprovement(BaseCallback):
    """Stops the run when more than ``max_no_improvement_evals``
    evaluations in a row have not beaten the best, counting after the
    first ``min_evals`` (SB3's; give it as
    ``EvalCallback(callback_after_eval=...)``)."""

    def __init__(self, max_no_improvement_evals, min_evals=0, verbose=0):
        super().__init__(verbose)
        self.max_no_improvement_evals = max_no_improvement_evals
        self.min_evals = min_evals
        self.last_best_mean_reward = -np.inf
        self.no_improvement_evals = 0

    def _init_callback(self):
        if self.parent is None:
            raise ValueError("StopTrainingOnNoModelImprovement is used as an EvalCallback's "
                             "callback_after_eval")

    def _on_step(self):
        go_on = True
        if self.n_calls > self.min_evals:
            if self.parent.best_mean_reward > self.last_best_mean_reward:
                self.no_improvement_evals = 0
            else:
                self.no_improvement_evals += 1
                if self.no_improvement_evals > self.max_no_improvement_evals:
                    go_on = False
        self.last_best_mean_reward = self.parent.best_mean_reward
        if not go_on and self.verbose >= 1:
            print(f"Stopping training because there was no new best model in the last "
                  f"{self.no_improvement_evals:d} evaluations")
        return go_on

    def _drl_needs(self):
        return False, False


class EvalCallback(EventCallback):
    """Evaluates the greedy policy every ``eval_freq`` vector steps
    (``eval_freq × n_envs`` env steps) on ``n_eval_episodes`` episodes,
    keeps the best model and the evaluation log (SB3's).

    The run evaluates on a fresh env like its training env (seeded apart
    from it), which plays the role of SB3's ``eval_env``: an ``eval_env``
    given must have the model's spaces. ``best_model_save_path`` receives
    ``best_model.zip`` at each new best (a saved model: the run's checkpoint
    of that step); ``log_path`` receives ``evaluations.npz`` with
    ``timesteps``, ``results`` (each episode's return) and ``ep_lengths``
    (each evaluation's mean length, drl's evaluations report the mean).
    ``callback_on_new_best`` is called at each new best,
    ``callback_after_eval`` after every evaluation; either answering False
    stops the run."""

    def __init__(self, eval_env=None, callback_on_new_best=None, callback_after_eval=None,
                 n_eval_episodes=5, eval_freq=10000, log_path=None, best_model_save_path=None,
                 deterministic=True, render=False, verbose=1, warn=True):
        super().__init__(callback_after_eval, verbose=verbose)
        if int(eval_freq) < 1 or int(n_eval_episodes) < 1:
            raise ValueError(f"eval_freq and n_eval_episodes must be at least 1, got "
                             f"{eval_freq} and {n_eval_episodes}")
        if not deterministic:
            raise ValueError("drl evaluates the greedy policy during training "
                             "(deterministic=True); evaluate_policy draws actions")
        if render:
            raise ValueError("drl does not render its evaluations during training; "
                             "`drl eval RUN --gif` draws an episode")
        self.eval_env = eval_env
        self.callback_on_new_best = callback_on_new_best
        if callback_on_new_best is not None:
            callback_on_new_best.parent = self
        self.n_eval_episodes = int(n_eval_episodes)
        self.eval_freq = int(eval_freq)
        self.best_mean_reward = -np.inf
        self.last_mean_reward = -np.inf
        self.deterministic = True
        self.warn = warn
        self.best_model_save_path = best_model_save_path
        self.log_path = None if log_path is None else os.path.join(log_path, "evaluations")
        self.evaluations_results = []
        self.evaluations_timesteps = []
        self.evaluations_length = []
        self._save_best = False

    def _init_callback(self):
        if self.eval_env is not None:
            from .model import _resolve_spaces

            spaces = _resolve_spaces(self.eval_env)
            if spaces is not None and spaces != self.model._spaces:
                raise ValueError("the eval_env has other spaces than the model's env")
        if self.best_model_save_path is not None:
            os.makedirs(self.best_model_save_path, exist_ok=True)
        if self.log_path is not None:
            os.makedirs(os.path.dirname(self.log_path), exist_ok=True)
        if self.callback_on_new_best is not None:
            self.callback_on_new_best.init_callback(self.model)

    def _drl_needs(self):
        return self._drl_per_step(), self.best_model_save_path is not None

    def _drl_tree(self):
        return [self]

    def _drl_evaluation(self, num_timesteps, returns, mean, std, mean_length):
        self.num_timesteps = num_timesteps
        self.n_calls = num_timesteps // max(1, self.model.n_envs)
        self.evaluations_timesteps.append(num_timesteps)
        self.evaluations_results.append(list(returns))
        self.evaluations_length.append([mean_length])
        if self.log_path is not None:
            np.savez(self.log_path, timesteps=np.asarray(self.evaluations_timesteps),
                     results=np.asarray(self.evaluations_results),
                     ep_lengths=np.asarray(self.evaluations_length))
        self.last_mean_reward = float(mean)
        if self.verbose >= 1:
            print(f"Eval num_timesteps={num_timesteps}, episode_reward={mean:.2f} +/- {std:.2f}")
            print(f"Episode length: {mean_length:.2f}")
        self.logger.record("eval/mean_reward", float(mean))
        self.logger.record("eval/mean_ep_length", float(mean_length))
        go_on = True
        if mean > self.best_mean_reward:
            if self.verbose >= 1:
                print("New best mean reward!")
            self._save_best = self.best_model_save_path is not None
            self.best_mean_reward = float(mean)
            if self.callback_on_new_best is not None:
                go_on = bool(self.callback_on_new_best.on_step())
        if self.callback is not None:
            go_on = bool(self._on_event()) and go_on
        return go_on

    def _drl_checkpoint(self, num_timesteps, path):
        # The run checkpoints right after each evaluation: this is the
        # evaluated policy.
        if self._save_best:
            self._save_best = False
            self.model._zip_checkpoint(
                path, os.path.join(self.best_model_save_path, "best_model.zip"), num_timesteps)

    def update_child_locals(self, locals_):
        super().update_child_locals(locals_)
        if self.callback_on_new_best is not None:
            self.callback_on_new_best.update_locals(locals_)


class CheckpointCallback(BaseCallback):
    """Saves the model every ``save_freq`` vector steps
    (``save_freq × n_envs`` env steps, rounded up to whole rollouts) to
    ``save_path/<name_prefix>_<steps>_steps.zip`` (SB3's). Each file is the
    run's own checkpoint of that step, a saved model with its replay buffer
    and normalisation statistics in it (``save_replay_buffer`` and
    ``save_vecnormalize`` are accepted for SB3's scripts)."""

    def __init__(self, save_freq, save_path, name_prefix="rl_model", save_replay_buffer=False,
                 save_vecnormalize=False, verbose=0):
        super().__init__(verbose)
        if int(save_freq) < 1:
            raise ValueError(f"save_freq must be at least 1, got {save_freq}")
        self.save_freq = int(save_freq)
        self.save_path = save_path
        self.name_prefix = name_prefix
        self.save_replay_buffer = save_replay_buffer
        self.save_vecnormalize = save_vecnormalize
        self._saved = 0

    def _init_callback(self):
        os.makedirs(self.save_path, exist_ok=True)

    def _drl_needs(self):
        return self._drl_per_step(), True

    def _drl_training_start(self, info):
        self._saved = int(info["start_step"])
        super()._drl_training_start(info)

    def _drl_checkpoint(self, num_timesteps, path):
        every = self.save_freq * max(1, self.model.n_envs)
        if num_timesteps // every <= self._saved // every:
            return
        target = os.path.join(self.save_path, f"{self.name_prefix}_{num_timesteps}_steps.zip")
        self.model._zip_checkpoint(path, target, num_timesteps)
        if self.verbose >= 2:
            print(f"Saving model checkpoint to {target}")
        self._saved = num_timesteps


def _as_callback(callback):
    """SB3's callback argument as one callback: None, a callback, a list of
    them, or a function ``f(locals, globals)``."""
    if callback is None or isinstance(callback, BaseCallback):
        return callback
    if isinstance(callback, (list, tuple)):
        return CallbackList(list(callback))
    if callable(callback):
        return ConvertCallback(callback)
    raise TypeError(f"a callback is a drl.callbacks.BaseCallback, a list of them or a function "
                    f"f(locals, globals), not {type(callback).__name__}")

