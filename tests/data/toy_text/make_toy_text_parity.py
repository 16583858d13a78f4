"""Records Gymnasium's toy-text episodes for drl's parity test
(tests/toy_text_parity.rs), one JSON line per episode:

    {"env_id", "kwargs", "seed" (the first reset's, null for the later
     unseeded ones of the same env), "initial_obs", "actions",
     "observations", "rewards", "terminated", "truncated"}

Per env and seed: three episodes on one env, the first reset seeded and the
others not (so the generator's stream carries over resets), actions drawn
by a generator of their own, each episode cut after MAX_STEPS steps if
neither flag ends it (CliffWalking has no time limit).

    python tests/data/toy_text/make_toy_text_parity.py tests/data/toy_text/toy_text.jsonl
"""

import json
import sys

import gymnasium as gym
import numpy as np

ENVS = [
    ("FrozenLake-v1", {}),
    ("FrozenLake-v1", {"is_slippery": False}),
    ("FrozenLake-v1", {"success_rate": 0.8}),
    ("FrozenLake8x8-v1", {}),
    ("CliffWalking-v1", {}),
    ("CliffWalkingSlippery-v1", {}),
    ("Taxi-v4", {}),
    ("Taxi-v4", {"is_rainy": True}),
]
SEEDS = [0, 1, 7, 42]
EPISODES = 3
MAX_STEPS = 150


def main(path):
    assert gym.__version__ == "1.4.0", gym.__version__
    with open(path, "w") as out:
        for env_id, kwargs in ENVS:
            for seed in SEEDS:
                env = gym.make(env_id, **kwargs)
                actions_rng = np.random.default_rng(10_000 + seed)
                for episode in range(EPISODES):
                    obs, _ = env.reset(seed=seed if episode == 0 else None)
                    record = {"env_id": env_id, "kwargs": kwargs,
                              "seed": seed if episode == 0 else None,
                              "initial_obs": int(obs), "actions": [], "observations": [],
                              "rewards": [], "terminated": [], "truncated": []}
                    for _ in range(MAX_STEPS):
                        action = int(actions_rng.integers(env.action_space.n))
                        obs, reward, terminated, truncated, _ = env.step(action)
                        record["actions"].append(action)
                        record["observations"].append(int(obs))
                        record["rewards"].append(float(reward))
                        record["terminated"].append(bool(terminated))
                        record["truncated"].append(bool(truncated))
                        if terminated or truncated:
                            break
                    out.write(json.dumps(record) + "\n")


if __name__ == "__main__":
    main(sys.argv[1])
