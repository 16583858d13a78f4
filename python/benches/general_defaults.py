"""How drl's default hyperparameters do on envs that have no preset.

A model made on a `gymnasium.Env` starts from the algorithm's `Default`
(presets are per drl env id). This script trains PPO, A2C and DQN with
those defaults, and with the defaults drl had before (rl-zoo's CartPole
tuning), and with SB3's own defaults where drl's differ, on three envs nobody tuned
for:

* `corridor`: a user-style custom env written here (walk right from cell 0
  to cell 5 within 30 steps, reward 1 at the goal; the Python tests' env);
* `catch`: bsuite's catch/0 (DeepMind's behaviour suite, PyPI `bsuite`),
  through a small dm_env -> Gymnasium adapter, its 10 x 5 board flattened;
* `cartpole`: bsuite's cartpole/0 (swing-free balance, 1,000 steps, reward
  1 a step while up), the same adapter.

Each (algorithm, settings, env) trains on seeds 1..S for N env steps and is
scored by `drl.evaluate_policy` (20 greedy episodes, on an env whose first
reset is seeded 10,000 + the seed). Same arguments, same numbers. Prints a Markdown
table and writes the numbers as JSON.

    pip install bsuite ./python
    python python/benches/general_defaults.py --steps 50000 --seeds 3 --out docs/data/general_defaults.json
"""

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import drl

# The struct defaults before this change (drl 2026-12-24): rl-zoo's
# CartPole-v1 tuning for DQN and PPO. A2C's did not change.
PREVIOUS = {
    "dqn": dict(learning_rate=2.3e-3, anneal_lr=True, target_update_interval=10,
                exploration_fraction=0.16, exploration_final_eps=0.04, net_arch=[256, 256],
                buffer_size=100_000, learning_starts=1000, batch_size=64, train_freq=256,
                gradient_steps=128),
    "ppo": dict(learning_rate=1e-3, num_envs=8, num_steps=32, anneal_lr=True, gamma=0.98,
                gae_lambda=0.8, num_minibatches=1, update_epochs=20, clip_vloss=True),
}

# SB3's own defaults where drl's differ: DQN's (drl's learner is faster)
# and A2C's (drl runs 16 envs with an entropy bonus).
SB3 = {
    "dqn": dict(learning_rate=1e-4, target_update_interval=10_000, buffer_size=1_000_000,
                learning_starts=100, batch_size=32, exploration_fraction=0.1),
    "a2c": dict(num_envs=1, learning_rate=7e-4, ent_coef=0.0),
}


class Corridor(gym.Env):
    """Walk right from cell 0 to cell 5 (reward 1); 30 steps at most."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(0.0, 5.0, shape=(1,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(2)
        self.position, self.t = 0, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.position, self.t = 0, 0
        return np.array([0.0], dtype=np.float32), {}

    def step(self, action):
        self.position = max(0, self.position + (1 if action == 1 else -1))
        self.t += 1
        at_goal = self.position == 5
        obs = np.array([self.position], dtype=np.float32)
        return obs, float(at_goal), at_goal, self.t >= 30 and not at_goal, {}


class FromDmEnv(gym.Env):
    """A bsuite (dm_env) environment as a Gymnasium one: the observation
    flattened to float32, a discrete action, `terminated` at a last step
    whose discount is 0 and `truncated` at one whose discount is not."""

    def __init__(self, bsuite_id):
        import bsuite

        self._id = bsuite_id
        self._env = bsuite.load_from_id(bsuite_id)
        shape = self._env.observation_spec().shape
        size = int(np.prod(shape))
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(self._env.action_spec().num_values)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            # bsuite envs take their seed when made (catch/0's is None: a
            # fresh one each time), so a seeded reset replaces the generator.
            self._env._rng = np.random.RandomState(seed)
        step = self._env.reset()
        return np.asarray(step.observation, dtype=np.float32).ravel(), {}

    def step(self, action):
        step = self._env.step(int(action))
        obs = np.asarray(step.observation, dtype=np.float32).ravel()
        last = step.last()
        terminated = last and step.discount == 0.0
        return obs, float(step.reward or 0.0), terminated, last and not terminated, {}


ENVS = {
    "corridor": Corridor,
    "catch": lambda: FromDmEnv("catch/0"),
    "cartpole": lambda: FromDmEnv("cartpole/0"),
}
CLASSES = {"ppo": drl.PPO, "a2c": drl.A2C, "dqn": drl.DQN}


def score(algo, settings, env_name, steps, seed):
    env = ENVS[env_name]()
    model = CLASSES[algo](env, seed=seed, verbose=0, **settings)
    start = time.perf_counter()
    model.learn(steps)
    seconds = time.perf_counter() - start
    # evaluate_policy resets unseeded; one seeded reset first fixes the
    # evaluation episodes' starts (a different stream from training's).
    evaluation = ENVS[env_name]()
    evaluation.reset(seed=10_000 + seed)
    mean, _ = drl.evaluate_policy(model, evaluation, n_eval_episodes=20, deterministic=True)
    return float(mean), seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--algos", default="ppo,a2c,dqn")
    parser.add_argument("--envs", default="corridor,catch,cartpole")
    parser.add_argument("--variant", action="append", default=[], metavar="ALGO:NAME=JSON",
                        help="more settings to compare, e.g. 'dqn:fast={\"learning_rate\": 1e-3}'")
    parser.add_argument("--no-previous", action="store_true", help="skip the previous defaults")
    parser.add_argument("--out")
    args = parser.parse_args()
    extra = {}
    for text in args.variant:
        head, settings = text.split("=", 1)
        algo, name = head.split(":", 1)
        extra.setdefault(algo, []).append((name, json.loads(settings)))
    rows = []
    for algo in args.algos.split(","):
        variants = [("default", {})]
        if algo in PREVIOUS and not args.no_previous:
            variants.append(("previous", PREVIOUS[algo]))
        if algo in SB3:
            variants.append(("sb3", SB3[algo]))
        variants += extra.get(algo, [])
        for label, settings in variants:
            for env_name in args.envs.split(","):
                results = [score(algo, settings, env_name, args.steps, s)
                           for s in range(1, args.seeds + 1)]
                returns = [r for r, _ in results]
                row = dict(algo=algo, settings=label, env=env_name, steps=args.steps,
                           returns=returns, seconds=[t for _, t in results])
                rows.append(row)
                print(f"| {algo} | {label} | {env_name} | {np.mean(returns):.2f} "
                      f"| {', '.join(f'{r:.2f}' for r in returns)} "
                      f"| {np.mean(row['seconds']):.1f} s |", flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(dict(date=time.strftime("%Y-%m-%d"), rows=rows), f, indent=1)


if __name__ == "__main__":
    main()
