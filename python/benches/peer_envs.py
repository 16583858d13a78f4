"""Environment steps per second in the reference implementations drl's envs
are compared with (docs/benchmarks.md, "Environments", "LunarLander",
"MinAtar"): Gymnasium's envs one at a time, their raw dynamics without
wrappers, MinAtar's Breakout, Gymnasium's SyncVectorEnv of 16 CartPoles and,
when installed, envpool's batched CartPole.

Every case draws its random actions before the clock starts, resets an
episode as soon as it ends and counts the resets in the time; each repeat is
one timed pass over the same actions (after one untimed warm-up pass over the
first ones), and the case reports the median, min and max over the repeats.

Groups (`--only`, comma-separated; all but `envpool1` by default):

  single     gymnasium.make(id) with its default wrappers (time limit, order
             enforcing, passive checker): CartPole-v1, Pendulum-v1,
             MountainCarContinuous-v0 for --steps a repeat, Acrobot-v1 for
             --steps/2, LunarLander-v3 for --steps/5
  unwrapped  CartPole-v1 and Pendulum-v1 as env.unwrapped, an episode cut
             at 500 steps by the loop itself, --steps a repeat
  minatar    minatar.Environment("breakout") with its defaults (sticky
             actions 0.1, difficulty ramping), act() then state() each
             step, --steps/2 a repeat
  vec        gymnasium.vector.SyncVectorEnv of 16 gymnasium.make
             ("CartPole-v1"), autoreset, 4 x --steps env steps a repeat
  envpool    envpool CartPole-v1, 16 envs on 2 threads, 10 x --steps
  envpool1   the same on 1 thread (only when named)

`--env ID` (repeatable) times further ids with the `single` loop (e.g.
MountainCar-v0, LunarLanderContinuous-v3), with the same per-id share of
--steps as above (LunarLander ids --steps/5, Acrobot --steps/2).

Run one benchmark at a time on a quiet machine and read figures only beside
drl's own measured in the same sitting (`cargo bench --bench envs`):

    python python/benches/peer_envs.py --steps 50000 --repeats 7 --only single,vec
    python python/benches/peer_envs.py --only minatar
    python python/benches/peer_envs.py --only single --env LunarLanderContinuous-v3 --json

Needs numpy and gymnasium (python/requirements-test.txt), Box2D and pygame
for LunarLander (`pip install box2d pygame`), MinAtar for `minatar`
(in requirements-test.txt), envpool for the envpool groups. A group whose
package is missing prints an error line and the others still run.
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "2")

import numpy as np

WARM_UP_STEPS = 1000
UNWRAPPED_EPISODE_CAP = 500
VEC_ENVS = 16

# The share of --steps one repeat runs, for the envs whose step costs more.
STEP_DIVISOR = {"Acrobot-v1": 2, "LunarLander-v3": 5, "LunarLanderContinuous-v3": 5}
SINGLE_IDS = ["CartPole-v1", "Pendulum-v1", "Acrobot-v1", "MountainCarContinuous-v0", "LunarLander-v3"]
UNWRAPPED_IDS = ["CartPole-v1", "Pendulum-v1"]
GROUPS = ["single", "unwrapped", "minatar", "vec", "envpool", "envpool1"]
DEFAULT_GROUPS = [g for g in GROUPS if g != "envpool1"]


def steps_for(env_id, steps):
    return max(1, steps // STEP_DIVISOR.get(env_id, 1))


def time_passes(run_pass, repeats):
    """Seconds of each of `repeats` calls of run_pass(repeat_index)."""
    seconds = []
    for r in range(repeats):
        start = time.perf_counter()
        run_pass(r)
        seconds.append(time.perf_counter() - start)
    return seconds


class Report:
    """Prints one result per case: a labelled line, or a JSON object per line."""

    def __init__(self, as_json):
        self.as_json = as_json

    def header(self, info):
        if self.as_json:
            print(json.dumps({"meta": info}), flush=True)
        else:
            print("# " + ", ".join(f"{k} {v}" for k, v in info.items()), flush=True)

    def rates(self, case, steps_per_pass, seconds, **settings):
        rates = [steps_per_pass / s for s in seconds]
        record = {
            "case": case,
            "unit": "steps/s",
            "median": round(statistics.median(rates), 1),
            "min": round(min(rates), 1),
            "max": round(max(rates), 1),
            "repeats": len(rates),
            "steps_per_repeat": steps_per_pass,
            **settings,
        }
        if self.as_json:
            print(json.dumps(record), flush=True)
        else:
            extra = ", ".join(f"{k}={v}" for k, v in settings.items())
            print(
                f"{case:<40} median {record['median']:>12,.0f} steps/s  "
                f"(min {record['min']:,.0f}, max {record['max']:,.0f}; "
                f"{len(rates)} x {steps_per_pass} steps{'; ' + extra if extra else ''})",
                flush=True,
            )

    def failure(self, case, error):
        if self.as_json:
            print(json.dumps({"case": case, "error": repr(error)}), flush=True)
        else:
            print(f"{case:<40} not run: {error!r}", flush=True)


def gym_episode_loop(env, actions, episode_cap=None):
    """Steps env through `actions`, resetting when an episode ends (or, with
    episode_cap, after that many steps)."""
    t = 0
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        t += 1
        if terminated or truncated or (episode_cap is not None and t >= episode_cap):
            env.reset()
            t = 0


def case_gym(report, env_id, steps, repeats, unwrapped):
    import gymnasium as gym

    env = gym.make(env_id)
    if unwrapped:
        env = env.unwrapped
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    cap = UNWRAPPED_EPISODE_CAP if unwrapped else None
    env.reset(seed=0)
    gym_episode_loop(env, actions[:WARM_UP_STEPS], cap)

    def one_pass(r):
        env.reset(seed=r)
        gym_episode_loop(env, actions, cap)

    seconds = time_passes(one_pass, repeats)
    env.close()
    if unwrapped:
        report.rates(f"gymnasium unwrapped {env_id}", steps, seconds, episode_cap=cap)
    else:
        report.rates(f"gymnasium {env_id}", steps, seconds, wrappers="gym.make defaults")


def case_minatar(report, steps, repeats):
    from minatar import Environment

    env = Environment("breakout")  # sticky_action_prob 0.1, difficulty ramping on
    env.seed(0)
    actions = np.random.default_rng(0).integers(0, env.num_actions(), size=steps).tolist()

    def run(acts):
        for action in acts:
            _, terminal = env.act(action)
            env.state()  # the 10x10xC observation an agent reads every step
            if terminal:
                env.reset()

    env.reset()
    run(actions[:WARM_UP_STEPS])

    def one_pass(_):
        env.reset()
        run(actions)

    seconds = time_passes(one_pass, repeats)
    report.rates(
        "minatar breakout (act + state)",
        steps,
        seconds,
        sticky_action_prob=0.1,
        num_actions=env.num_actions(),
        state_shape=list(env.state_shape()),
    )


def case_sync_vec(report, env_id, n_envs, total_steps, repeats):
    import gymnasium as gym

    venv = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n_envs)])
    venv.action_space.seed(0)
    batches = [venv.action_space.sample() for _ in range(max(1, total_steps // n_envs))]
    venv.reset(seed=0)
    for action in batches[: WARM_UP_STEPS // n_envs]:
        venv.step(action)

    def one_pass(r):
        venv.reset(seed=r)
        for action in batches:
            venv.step(action)  # finished copies reset themselves

    seconds = time_passes(one_pass, repeats)
    venv.close()
    report.rates(f"gymnasium SyncVectorEnv x{n_envs} {env_id}", len(batches) * n_envs, seconds, n_envs=n_envs)


def case_envpool(report, env_id, n_envs, threads, total_steps, repeats):
    import envpool

    pool = envpool.make_gymnasium(env_id, num_envs=n_envs, num_threads=threads, seed=0)
    rng = np.random.default_rng(0)
    n_actions = pool.action_space.n
    batches = [rng.integers(0, n_actions, size=n_envs) for _ in range(max(1, total_steps // n_envs))]
    pool.reset()
    for action in batches[: WARM_UP_STEPS // n_envs]:
        pool.step(action)

    def one_pass(_):
        pool.reset()
        for action in batches:
            pool.step(action)

    seconds = time_passes(one_pass, repeats)
    report.rates(
        f"envpool x{n_envs} ({threads} thread{'s' if threads > 1 else ''}) {env_id}",
        len(batches) * n_envs,
        seconds,
        n_envs=n_envs,
        num_threads=threads,
    )


def versions():
    from importlib import metadata

    info = {"python": platform.python_version()}
    for dist in ("numpy", "gymnasium", "Box2D", "MinAtar", "envpool"):
        try:
            info[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    info["OMP_NUM_THREADS"] = os.environ.get("OMP_NUM_THREADS")
    return info


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=50_000, help="base steps a repeat (default 50000); see the groups for each case's share")
    p.add_argument("--repeats", type=int, default=5, help="timed passes per case; the median is reported (default 5)")
    p.add_argument("--only", default="", help=f"comma-separated groups out of {','.join(GROUPS)} (default: all but envpool1)")
    p.add_argument("--env", action="append", default=[], metavar="ID", help="also time this Gymnasium id with the single-env loop (repeatable)")
    p.add_argument("--json", action="store_true", help="one JSON object per line instead of labelled lines")
    args = p.parse_args(argv)
    groups = [g for g in args.only.split(",") if g] if args.only else list(DEFAULT_GROUPS)
    unknown = sorted(set(groups) - set(GROUPS))
    if unknown:
        p.error(f"unknown group(s) {','.join(unknown)}; choose from {','.join(GROUPS)}")
    if args.steps < 1 or args.repeats < 1:
        p.error("--steps and --repeats must be positive")
    args.groups = groups
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    report = Report(args.json)
    report.header(versions())
    steps, repeats = args.steps, args.repeats

    def attempt(case, fn, *fn_args):
        try:
            fn(report, *fn_args)
        except Exception as error:  # noqa: BLE001 - a missing package skips its case only
            report.failure(case, error)

    if "single" in args.groups:
        for env_id in SINGLE_IDS:
            attempt(f"gymnasium {env_id}", case_gym, env_id, steps_for(env_id, steps), repeats, False)
    for env_id in args.env:
        attempt(f"gymnasium {env_id}", case_gym, env_id, steps_for(env_id, steps), repeats, False)
    if "unwrapped" in args.groups:
        for env_id in UNWRAPPED_IDS:
            attempt(f"gymnasium unwrapped {env_id}", case_gym, env_id, steps, repeats, True)
    if "minatar" in args.groups:
        attempt("minatar breakout", case_minatar, steps // 2, repeats)
    if "vec" in args.groups:
        attempt("gymnasium SyncVectorEnv", case_sync_vec, "CartPole-v1", VEC_ENVS, 4 * steps, repeats)
    for group, threads in (("envpool", 2), ("envpool1", 1)):
        if group in args.groups:
            attempt(f"envpool x{VEC_ENVS} ({threads} thread{'s' if threads > 1 else ''}) CartPole-v1", case_envpool, "CartPole-v1", VEC_ENVS, threads, 10 * steps, repeats)


if __name__ == "__main__":
    main()
