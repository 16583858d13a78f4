"""What a Python callback costs a drl model's learn: --steps env steps
without a callback and with a trivial ``_on_step`` (returns True),
interleaved, --repeats timed learns each; the difference over the
callback's calls is the cost of one call (one GIL acquisition and one
Python method call per vector step). Cases: PPO on CartPole-v1 with the
preset's 8 envs (a call per 8 env steps) and with one env (a call per env
step), and DQN's warm-up on one env (random actions, no updates: little
but the loop, so the call's cost stands out). The figures are from the
medians and from the fastest learns (less disturbed by other load). One
JSON line per case.

    python python/benches/bench_callback.py --steps 20000 --repeats 9
"""

import argparse
import json
import statistics
import time

import drl
from drl.callbacks import BaseCallback


class Trivial(BaseCallback):
    """Does nothing but answer on every step."""

    def _on_step(self):
        return True


CASES = {
    "ppo x8": (drl.PPO, 8, {}),
    "ppo x1": (drl.PPO, 1, {"num_envs": 1, "num_steps": 256}),
    "dqn warm-up x1": (drl.DQN, 1, {"learning_starts": 10**9}),
}


def timed(case, steps, with_callback):
    """Seconds of one learn of `steps` env steps, and the callback's calls."""
    algo, num_envs, settings = CASES[case]
    model = algo("CartPole-v1", seed=1, **settings)
    callback = Trivial() if with_callback else None
    t0 = time.perf_counter()
    model.learn(steps, callback=callback)
    elapsed = time.perf_counter() - t0
    calls = model.num_timesteps // num_envs
    if callback is not None:
        assert callback.n_calls == calls, (callback.n_calls, calls)
    return elapsed, calls


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--repeats", type=int, default=9)
    args = p.parse_args()
    for case in CASES:
        timed(case, args.steps, True)  # warm up
        without, with_ = [], []
        calls = 0
        for _ in range(args.repeats):
            without.append(timed(case, args.steps, False)[0])
            seconds, calls = timed(case, args.steps, True)
            with_.append(seconds)
        base, cb = statistics.median(without), statistics.median(with_)
        print(json.dumps({
            "bench": "a trivial Python _on_step", "case": case, "env_steps": args.steps,
            "calls": calls, "median_s_without": round(base, 4), "median_s_with": round(cb, 4),
            "us_per_call_median": round((cb - base) / calls * 1e6, 2),
            "min_s_without": round(min(without), 4), "min_s_with": round(min(with_), 4),
            "us_per_call_min": round((min(with_) - min(without)) / calls * 1e6, 2),
        }), flush=True)


if __name__ == "__main__":
    main()
