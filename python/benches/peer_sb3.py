"""Wall clock of one stable-baselines3 training run on CPU, and the greedy
return it reaches: the SB3 side of docs/benchmarks.md's learning
comparisons (DQN, PPO and A2C on CartPole-v1, SAC and TD3 on Pendulum-v1).

One run: the env built with SB3's make_vec_env(id, n_envs, seed), the model
on device "cpu" with the given seed, model.learn(total_timesteps=--steps)
timed alone (setup and evaluation are timed apart), then
evaluate_policy(model, gymnasium.make(id), --eval-episodes, deterministic)
with the evaluation env first reset from seed 1000 + --seed. PyTorch runs on
--threads intra-op threads (default 2; OMP_NUM_THREADS and MKL_NUM_THREADS
are set to the same before torch is imported, unless already set).

Settings per algorithm (SB3's own defaults unless said; the report lists
what the model actually used):

  ppo  CartPole-v1, 100k steps: MlpPolicy 64-64 tanh, 2048 steps per env
       a rollout, minibatch 64, 10 epochs, lr 3e-4 (SB3 defaults)
  a2c  CartPole-v1, 500k steps (run it with --n-envs 16): 5 steps per env,
       RMSprop lr 7e-4, 64-64 tanh (SB3 defaults)
  dqn  CartPole-v1, 100k steps, rl-baselines3-zoo's tuned CartPole-v1
       settings: lr 2.3e-3, batch 64, buffer 100k, learning_starts 1000,
       gamma 0.99, target update every 10 steps, train_freq 256 with 128
       gradient steps, exploration 16% of the run down to 0.04, net 256-256
  sac  Pendulum-v1, 20k steps: lr 3e-4, batch 256, buffer 1M,
       learning_starts 100, one gradient step per env step, 256-256
  td3  Pendulum-v1, 20k steps: lr 1e-3, batch 256, buffer 1M,
       learning_starts 100, policy delay 2, no action noise, 400-300

Usage (one run at a time, on a quiet machine):

    python python/benches/peer_sb3.py ppo --n-envs 1 --steps 100000
    python python/benches/peer_sb3.py dqn --steps 100000 --seed 3
    python python/benches/peer_sb3.py sac --steps 20000 --json
    python python/benches/peer_sb3.py a2c --n-envs 16 --steps 500000

Needs stable-baselines3, torch and gymnasium (`pip install
stable-baselines3 gymnasium`; torch comes with SB3).
"""

import argparse
import json
import os
import sys
import time

ALGOS = ["ppo", "dqn", "sac", "td3", "a2c"]
DEFAULT_ENV = {"ppo": "CartPole-v1", "dqn": "CartPole-v1", "a2c": "CartPole-v1", "sac": "Pendulum-v1", "td3": "Pendulum-v1"}
DEFAULT_STEPS = {"ppo": 100_000, "dqn": 100_000, "a2c": 500_000, "sac": 20_000, "td3": 20_000}

# rl-baselines3-zoo, hyperparams/dqn.yml, CartPole-v1.
ZOO_DQN_CARTPOLE = {
    "learning_rate": 2.3e-3,
    "batch_size": 64,
    "buffer_size": 100_000,
    "learning_starts": 1000,
    "gamma": 0.99,
    "target_update_interval": 10,
    "train_freq": 256,
    "gradient_steps": 128,
    "exploration_fraction": 0.16,
    "exploration_final_eps": 0.04,
    "policy_kwargs": {"net_arch": [256, 256]},
}

# Attributes worth reporting, where the algorithm has them.
REPORTED = [
    "learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "ent_coef",
    "vf_coef", "buffer_size", "learning_starts", "train_freq", "gradient_steps",
    "target_update_interval", "exploration_fraction", "exploration_final_eps", "policy_delay", "tau",
]


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("algo", choices=ALGOS)
    p.add_argument("--env", default=None, help="Gymnasium id (default: CartPole-v1 for ppo/dqn/a2c, Pendulum-v1 for sac/td3)")
    p.add_argument("--n-envs", type=int, default=1, help="parallel envs in make_vec_env (default 1)")
    p.add_argument("--steps", type=int, default=None, help="total_timesteps for learn() (default: 100k ppo/dqn, 500k a2c, 20k sac/td3)")
    p.add_argument("--seed", type=int, default=0, help="seed of the env and the model (default 0)")
    p.add_argument("--eval-episodes", type=int, default=20, help="deterministic evaluation episodes after training (default 20)")
    p.add_argument("--threads", type=int, default=2, help="torch intra-op threads (default 2)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of labelled lines")
    args = p.parse_args(argv)
    args.env = args.env or DEFAULT_ENV[args.algo]
    args.steps = args.steps or DEFAULT_STEPS[args.algo]
    if args.n_envs < 1 or args.steps < 1 or args.eval_episodes < 1 or args.threads < 1:
        p.error("--n-envs, --steps, --eval-episodes and --threads must be positive")
    return args


def settings_of(model):
    used = {}
    for name in REPORTED:
        if hasattr(model, name):
            value = getattr(model, name)
            if callable(value):  # a schedule: its value at the start
                value = value(1.0)
            elif hasattr(value, "frequency"):  # TrainFreq(frequency, unit)
                value = f"{value.frequency} {value.unit.value}"
            used[name] = value if isinstance(value, (int, float, str, bool)) or value is None else str(value)
    net_arch = getattr(model.policy, "net_arch", None)
    used["net_arch"] = net_arch if isinstance(net_arch, (list, dict)) else str(net_arch)
    activation = getattr(model.policy, "activation_fn", None)
    if activation is not None:
        used["activation"] = activation.__name__
    used["optimizer"] = type(getattr(model.policy, "optimizer", None) or model.actor.optimizer).__name__
    return used


def build(args):
    import stable_baselines3 as sb3
    from stable_baselines3.common.env_util import make_vec_env

    env = make_vec_env(args.env, n_envs=args.n_envs, seed=args.seed)
    common = {"device": "cpu", "seed": args.seed, "verbose": 0}
    if args.algo == "dqn":
        return sb3.DQN("MlpPolicy", env, **common, **ZOO_DQN_CARTPOLE), "rl-zoo CartPole-v1"
    cls = {"ppo": sb3.PPO, "a2c": sb3.A2C, "sac": sb3.SAC, "td3": sb3.TD3}[args.algo]
    return cls("MlpPolicy", env, **common), "SB3 defaults"


def run(args):
    import gymnasium as gym
    import stable_baselines3
    import torch
    from stable_baselines3.common.evaluation import evaluate_policy

    torch.set_num_threads(args.threads)
    start = time.perf_counter()
    model, preset = build(args)
    setup_s = time.perf_counter() - start

    start = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    train_s = time.perf_counter() - start

    eval_env = gym.make(args.env)
    eval_env.reset(seed=1000 + args.seed)
    start = time.perf_counter()
    mean_return, std_return = evaluate_policy(model, eval_env, n_eval_episodes=args.eval_episodes, deterministic=True, warn=False)
    eval_s = time.perf_counter() - start

    steps_done = int(model.num_timesteps)
    return {
        "case": f"sb3 {args.algo} {args.env} n_envs={args.n_envs}",
        "requested_steps": args.steps,
        "steps": steps_done,
        "train_wall_s": round(train_s, 2),
        "steps_per_s": round(steps_done / train_s, 1),
        "setup_s": round(setup_s, 2),
        "eval_mean_return": round(float(mean_return), 2),
        "eval_std_return": round(float(std_return), 2),
        "eval_episodes": args.eval_episodes,
        "eval_first_reset_seed": 1000 + args.seed,
        "eval_s": round(eval_s, 2),
        "seed": args.seed,
        "preset": preset,
        "settings": settings_of(model),
        "sb3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gym.__version__,
        "torch_threads": torch.get_num_threads(),
    }


def print_labelled(r):
    print(f"{r['case']}, seed {r['seed']} ({r['preset']}; SB3 {r['sb3']}, torch {r['torch']} on {r['torch_threads']} thread(s))")
    print(f"  training:   {r['train_wall_s']:.2f} s wall for {r['steps']} steps ({r['steps_per_s']:,.0f} steps/s; {r['requested_steps']} requested)")
    print(f"  evaluation: {r['eval_mean_return']:.2f} +- {r['eval_std_return']:.2f} over {r['eval_episodes']} deterministic episodes (first reset seed {r['eval_first_reset_seed']}, {r['eval_s']:.2f} s)")
    print(f"  setup:      {r['setup_s']:.2f} s")
    print("  settings:   " + ", ".join(f"{k}={v}" for k, v in r["settings"].items()), flush=True)


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    # OpenMP reads these when torch loads, so they are set before the import.
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))
    os.environ.setdefault("MKL_NUM_THREADS", str(args.threads))
    result = run(args)
    if args.json:
        print(json.dumps(result), flush=True)
    else:
        print_labelled(result)


if __name__ == "__main__":
    main()
