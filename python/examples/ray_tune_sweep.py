"""A seed × hyperparameter sweep of drl training as Ray Tune trials.

Each trial is one ``drl.train`` call in its own run directory, followed by
a greedy evaluation of the trained policy (``drl.load``); Ray Tune spreads
the trials over whatever cluster ``ray.init`` reaches, so the same script
runs on a laptop and on a cluster:

    python python/examples/ray_tune_sweep.py --out /tmp/sweep                  # this machine
    python python/examples/ray_tune_sweep.py --address ray://head:10001 \\
        --out /shared/sweep                                                    # a Ray cluster

On a cluster every node needs drl installed (``pip install ./python``) and
``--out`` on storage every node can write. The results table has one row
per trial: its hyperparameters, seed, final greedy return and run dir.
"""

import argparse
import itertools
import json
import pathlib
import statistics

import ray
from ray import tune

import drl


def evaluate(run_dir, episodes, seed=100):
    """The mean return of the run's greedy policy over ``episodes`` episodes
    (the first reset seeded, as ``drl eval``'s)."""
    policy = drl.load(run_dir)
    env = drl.make(policy.env_id)
    returns = []
    obs, _ = env.reset(seed=seed)
    for _ in range(episodes):
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy.act(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
        obs, _ = env.reset()
    return statistics.mean(returns)


def trial(config):
    """One Tune trial: train, then evaluate; the dict returned is its result."""
    hyper = dict(config["hyperparameters"])
    label = ",".join(f"{k}={v}" for k, v in sorted(hyper.items())) or "defaults"
    out = pathlib.Path(config["out"]) / f"{label}-s{config['seed']}"
    run = drl.train(config["algo"], env=config["env"], steps=config["steps"], seed=config["seed"],
                    out=out, threads=1, tensorboard=False, **hyper)
    return {"mean_return": evaluate(run, config["episodes"]), "run_dir": str(run)}


def sweep(algo, env, steps, seeds, grid, out, episodes=10, address=None):
    """Runs every combination of ``grid`` (a dict of lists) × ``seeds`` as
    Tune trials; returns one dict per trial."""
    ray.init(address=address, ignore_reinit_error=True, include_dashboard=False,
             log_to_driver=False)
    keys = sorted(grid)
    points = [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]
    tuner = tune.Tuner(
        tune.with_resources(trial, {"cpu": 1}),
        param_space={
            "algo": algo, "env": env, "steps": steps, "episodes": episodes,
            "out": str(pathlib.Path(out).resolve()),
            "seed": tune.grid_search(list(seeds)),
            "hyperparameters": tune.grid_search(points),
        },
        run_config=tune.RunConfig(storage_path=str(pathlib.Path(out).resolve() / "ray"),
                                  name=f"{algo}-{env.replace('/', '-')}", verbose=0),
    )
    results = tuner.fit()
    rows = []
    for result in results:
        if result.error:
            raise RuntimeError(f"a trial failed: {result.error}")
        rows.append({**result.config["hyperparameters"], "seed": result.config["seed"],
                     "mean_return": result.metrics["mean_return"],
                     "run_dir": result.metrics["run_dir"]})
    return sorted(rows, key=lambda r: (json.dumps({k: r[k] for k in keys}), r["seed"]))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", default="ppo")
    p.add_argument("--env", default="CartPole-v1")
    p.add_argument("--steps", type=int, default=50_000)
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--grid", default='{"learning_rate": [0.001, 0.0003]}',
                   help="JSON object: hyperparameter -> list of values")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--out", default="sweeps/ray")
    p.add_argument("--address", default=None, help="a Ray cluster (default: start one here)")
    a = p.parse_args()
    rows = sweep(a.algo, a.env, a.steps, a.seeds, json.loads(a.grid), a.out, a.episodes, a.address)
    keys = sorted(json.loads(a.grid))
    print("| " + " | ".join(keys) + " | seed | final greedy return | run dir |")
    print("|" + "---|" * (len(keys) + 3))
    for r in rows:
        print("| " + " | ".join(str(r[k]) for k in keys)
              + f" | {r['seed']} | {r['mean_return']:.1f} | {r['run_dir']} |")


if __name__ == "__main__":
    main()
