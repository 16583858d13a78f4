"""Steps per second of a 16-env CartPole batch stepped from Python, in one
sitting: drl.make_vec (the arrays refilled in place, and with Gymnasium's
copies), Gymnasium's SyncVectorEnv, and envpool when it is installed;
then SB3's PPO for --sb3-steps on drl's vector env and on SB3's own
(DummyVecEnv over gymnasium.make) when stable-baselines3 is installed.
Random actions, fixed in advance; the median of --repeats timed passes.
One JSON line per case.

    python python/benches/bench_vec.py --steps 200000 --repeats 7 [--sb3-steps 50000]
"""

import argparse
import json
import statistics
import time

import numpy as np
import gymnasium as gym

import drl


def timed(name, reset, step, actions, n_envs, repeats):
    reset(0)
    for a in actions[:100]:
        step(a)
    rates = []
    for r in range(repeats):
        reset(r)
        t0 = time.perf_counter()
        for a in actions:
            step(a)
        rates.append(len(actions) * n_envs / (time.perf_counter() - t0))
    print(json.dumps({"bench": name, "median_steps_per_s": statistics.median(rates),
                      "min": min(rates), "max": max(rates), "n_envs": n_envs}), flush=True)
    return statistics.median(rates)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--env", default="CartPole-v1")
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--sb3-steps", type=int, default=0)
    a = p.parse_args()
    n = a.envs
    rng = np.random.default_rng(0)
    actions = [rng.integers(0, 2, size=n) for _ in range(a.steps // n)]

    for copy in (False, True):
        envs = drl.make_vec(a.env, n, copy=copy)
        timed(f"drl_make_vec{n}{'' if copy else '_nocopy'}/{a.env}",
              lambda r: envs.reset(seed=r), envs.step, actions, n, a.repeats)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(a.env) for _ in range(n)])
    timed(f"gym_syncvec{n}/{a.env}", lambda r: sync.reset(seed=r), sync.step, actions, n, a.repeats)
    try:
        import envpool
        pool = envpool.make_gymnasium(a.env, num_envs=n, num_threads=2, seed=0)
        timed(f"envpool{n}_t2/{a.env}", lambda r: pool.reset(), pool.step, actions, n, a.repeats)
    except ImportError:
        print(json.dumps({"bench": "envpool", "error": "not installed"}))

    if a.sb3_steps:
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_util import make_vec_env
        from drl.sb3 import VecEnv as DrlSb3VecEnv
        for name, venv in [("drl.sb3.VecEnv", DrlSb3VecEnv(a.env, 8)),
                           ("DummyVecEnv(gymnasium.make)", make_vec_env(a.env, n_envs=8, seed=0))]:
            model = PPO("MlpPolicy", venv, n_steps=32, batch_size=256, gae_lambda=0.8, gamma=0.98,
                        n_epochs=20, ent_coef=0.0, learning_rate=1e-3, clip_range=0.2, seed=0,
                        device="cpu", verbose=0)
            t0 = time.perf_counter()
            model.learn(a.sb3_steps)
            wall = time.perf_counter() - t0
            from stable_baselines3.common.evaluation import evaluate_policy
            mean, std = evaluate_policy(model, gym.make(a.env), n_eval_episodes=10, deterministic=True)
            print(json.dumps({"bench": f"sb3_ppo/{name}", "steps": a.sb3_steps, "wall_s": wall,
                              "eval_mean_return": mean, "eval_std": std}), flush=True)


if __name__ == "__main__":
    main()
