"""``evaluate_policy``, as Stable-Baselines3's
(``stable_baselines3.common.evaluation.evaluate_policy``)."""

import numpy as np
import gymnasium as gym
from gymnasium.vector import AutoresetMode, VectorEnv

__all__ = ["evaluate_policy"]


def _episodes_on_env(model, env, n_eval_episodes, deterministic, render, callback):
    """Each episode's (return, length) on one ``gymnasium.Env``."""
    rewards, lengths = [], []
    for _ in range(n_eval_episodes):
        obs, info = env.reset()
        total, length, start, done = 0.0, 0, True, False
        while not done:
            action, _ = model.predict(obs, episode_start=np.array([start]),
                                      deterministic=deterministic)
            if isinstance(env.action_space, gym.spaces.Discrete):
                # An int, as a Gymnasium env takes a discrete action (the
                # toy-text envs index their tables with it).
                action = int(action)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            length += 1
            start, done = False, bool(terminated or truncated)
            if callback is not None:
                callback(locals(), globals())
            if render:
                env.render()
        # A Monitor-style wrapper's own count wins (as SB3's Monitor does).
        episode = info.get("episode") if isinstance(info, dict) else None
        if episode is not None and "r" in episode:
            total, length = float(np.asarray(episode["r"]).item()), int(np.asarray(episode["l"]).item())
        rewards.append(total)
        lengths.append(length)
    return rewards, lengths


def _episodes_on_vector_env(model, env, n_eval_episodes, deterministic, render, callback):
    """Each episode's (return, length) on a Gymnasium vector env (any
    autoreset mode) or an SB3 ``VecEnv``, ``(n + i) // num_envs``
    episodes from env ``i`` as SB3 counts them."""
    n = env.num_envs
    targets = np.array([(n_eval_episodes + i) // n for i in range(n)], dtype=int)
    counts = np.zeros(n, dtype=int)
    totals = np.zeros(n)
    steps = np.zeros(n, dtype=int)
    starts = np.ones(n, dtype=bool)
    rewards, lengths = [], []
    gymnasium = isinstance(env, VectorEnv)
    next_step = gymnasium and env.metadata.get("autoreset_mode",
                                               AutoresetMode.NEXT_STEP) == AutoresetMode.NEXT_STEP
    resetting = np.zeros(n, dtype=bool)
    obs = env.reset()[0] if gymnasium else env.reset()
    while (counts < targets).any():
        actions, _ = model.predict(obs, episode_start=starts, deterministic=deterministic)
        if gymnasium:
            obs, reward, terminated, truncated, _ = env.step(actions)
            dones = np.logical_or(terminated, truncated)
        else:
            obs, reward, dones, _ = env.step(actions)
        starts = np.zeros(n, dtype=bool)
        for i in range(n):
            if resetting[i]:
                # NEXT_STEP: this step only reset env i.
                resetting[i], starts[i] = False, True
                continue
            if counts[i] >= targets[i]:
                continue
            totals[i] += float(reward[i])
            steps[i] += 1
            if dones[i]:
                rewards.append(float(totals[i]))
                lengths.append(int(steps[i]))
                counts[i] += 1
                totals[i], steps[i] = 0.0, 0
                resetting[i] = next_step
                starts[i] = not next_step
        if callback is not None:
            callback(locals(), globals())
        if render:
            env.render()
    return rewards, lengths


def evaluate_policy(model, env, n_eval_episodes=10, deterministic=True, render=False,
                    callback=None, reward_threshold=None, return_episode_rewards=False,
                    warn=True):
    """Plays ``n_eval_episodes`` episodes of ``model``'s policy on ``env``
    and returns ``(mean_reward, std_reward)``, or with
    ``return_episode_rewards`` the lists ``(episode_rewards,
    episode_lengths)``, as SB3's ``evaluate_policy``.

    ``env`` is a ``gymnasium.Env``, a drl env id (made with ``drl.make``),
    a Gymnasium vector env, an SB3 ``VecEnv`` or a PettingZoo
    ``ParallelEnv`` (for a multi-agent model: played in its joint view, an
    episode's reward the team's mean); ``model`` anything with
    SB3's ``predict`` (a drl model, or an SB3 one). Resets are unseeded, as
    SB3's; an episode's return and length are the env's ``info["episode"]``
    when a Monitor-style wrapper reports them. ``callback(locals,
    globals)`` is called after every step; with ``reward_threshold`` a
    lower mean is an ``AssertionError``.
    """
    if int(n_eval_episodes) < 1:
        raise ValueError(f"n_eval_episodes must be at least 1, got {n_eval_episodes}")
    from .training import is_parallel_env, register

    if is_parallel_env(env):
        # A PettingZoo env plays in its joint view, as the multi-agent
        # models act: the team's mean reward per step.
        env = register(env)
    if isinstance(env, str):
        from .envs import make

        env = make(env)
    if isinstance(env, gym.Env):
        rewards, lengths = _episodes_on_env(model, env, int(n_eval_episodes), deterministic,
                                            render, callback)
    elif hasattr(env, "num_envs") and hasattr(env, "step"):
        rewards, lengths = _episodes_on_vector_env(model, env, int(n_eval_episodes),
                                                   deterministic, render, callback)
    else:
        raise TypeError(f"evaluate_policy takes a gymnasium.Env, a drl env id, a vector env or a "
                        f"PettingZoo ParallelEnv, not {type(env).__name__}")
    mean, std = float(np.mean(rewards)), float(np.std(rewards))
    if reward_threshold is not None:
        assert mean > reward_threshold, (
            f"mean reward below threshold: {mean:.2f} < {reward_threshold:.2f}")
    if return_episode_rewards:
        return rewards, lengths
    return mean, std
