"""Gymnasium's LunarLander-v3 (discrete and continuous) as reference
statistics for drl's port: what docs/benchmarks.md's "Parity with Gymnasium"
table compares with, and what tests/lunar_lander.rs reads (point
DRL_PARITY_DIR at a folder holding the output).

The document (JSON, one file) holds:

  env.<variant>.reset_reference   for each of --reference-seeds: the terrain
        heights after the helipad is flattened, the smoothed heights the
        ground is built from, the initial push, the two dispersion uniforms
        the first step draws, and the observation reset() returns (reset
        takes one physics step). The draws are replayed on a generator
        seeded as reset seeds Gymnasium's, and checked against the env
        itself (generator state after reset, the ground's edges).
  env.<variant>.reset_obs_stats   min, max, mean, std (ddof 0) of the reset
        observation over --reset-seeds
  env.<variant> (the rest)        the spec: id, kwargs, time limit, reward
        threshold, gravity and wind settings, spaces, helipad position
  runs.<variant>_<policy>         one episode per seed of --seeds from
        reset(seed): each return, length and outcome (landed_at_rest,
        crashed, out_of_bounds, truncated), with their summary (n, mean,
        std, min, max), the mean length, the fraction of returns >= 200 and
        the outcome counts. Policies: Gymnasium's own heuristic controller,
        and a uniform random one drawn from Python's random.Random(seed):
        randrange(4) for discrete, two uniform(-1, 1) as float32 for
        continuous
  module_constants, source_lines  the module's constants, and the
        statements of its source that fix the solver iterations, terrain,
        fixtures, leg joints, push, dispersion, reward and termination (as
        ast.unparse writes them), with the file's sha256
  versions                        Python, Gymnasium, numpy, Box2D

Run (a few seconds; deterministic, so a rerun with the same versions gives
the same file):

    python python/benches/lunarlander_stats.py                 # -> docs/data/lunarlander_stats.json
    python python/benches/lunarlander_stats.py --seeds 0-9 --reset-seeds 1000-1099 --out /tmp/ll.json

Needs gymnasium, numpy, Box2D and pygame (`pip install gymnasium box2d
pygame`; Gymnasium's box2d package imports pygame).
"""

import argparse
import ast
import hashlib
import inspect
import json
import platform
import random
import re
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
DEFAULT_OUT = REPO / "docs" / "data" / "lunarlander_stats.json"
VARIANTS = {"discrete": False, "continuous": True}
ENV_ID = "LunarLander-v3"
LANDED = 200.0

CONSTANTS = [
    "FPS", "SCALE", "MAIN_ENGINE_POWER", "SIDE_ENGINE_POWER", "INITIAL_RANDOM", "LANDER_POLY",
    "LEG_AWAY", "LEG_DOWN", "LEG_W", "LEG_H", "LEG_SPRING_TORQUE", "SIDE_ENGINE_HEIGHT",
    "SIDE_ENGINE_AWAY", "MAIN_ENGINE_Y_LOCATION", "VIEWPORT_W", "VIEWPORT_H",
]

# What fixes the dynamics beyond the constants: for each fact, the kind of
# syntax node and a pattern its text (ast.unparse, spaces removed) must match;
# every match is kept, in source order.
SOURCE_FACTS = {
    "world_step": (ast.Call, r"\.world\.Step\("),
    "terrain_chunks": (ast.Assign, r"^CHUNKS="),
    "terrain_heights": (ast.Assign, r"^height=self\.np_random"),
    "terrain_smoothing": (ast.Assign, r"^smooth_y="),
    "terrain_edges": (ast.Call, r"CreateEdgeFixture\(vertices=\[p1"),
    "lander_fixture": (ast.Call, r"^fixtureDef\(.*density=5\.0"),
    "leg_fixture": (ast.Call, r"^fixtureDef\(.*density=1\.0"),
    "leg_joint": (ast.Call, r"^revoluteJointDef\("),
    "leg_limits": (ast.Assign, r"^rjd\.(lower|upper)Angle="),
    "initial_push": (ast.Call, r"ApplyForceToCenter\(\(self\.np_random\.uniform\(-INITIAL_RANDOM"),
    "dispersion": (ast.Assign, r"^dispersion="),
    "shaping": (ast.Assign, r"^shaping="),
    "fuel": (ast.AugAssign, r"^reward-="),
    "terminal": (ast.If, r"reward=[-+]?100$"),
    "reset_steps_once": (ast.Return, r"^return\(?self\.step\("),
}


def seed_range(text):
    first, _, last = text.partition("-")
    first, last = int(first), int(last or first)
    if last < first:
        raise argparse.ArgumentTypeError(f"empty seed range {text!r}")
    return first, last


def seeds_of(bounds):
    return range(bounds[0], bounds[1] + 1)


def floats(values):
    return [float(v) for v in values]


def summary(values):
    a = np.asarray(values, dtype=np.float64)
    return {"n": int(a.size), "mean": float(a.mean()), "std": float(a.std()), "min": float(a.min()), "max": float(a.max())}


def make(continuous):
    import gymnasium as gym

    return gym.make(ENV_ID, continuous=continuous)


def space_of(space):
    from gymnasium import spaces

    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    return {
        "type": type(space).__name__, "shape": list(space.shape), "dtype": str(space.dtype),
        "low": floats(space.low), "high": floats(space.high),
    }


def reset_reference(env, seed):
    """The reset draws of `seed`, replayed, and checked against the env."""
    from gymnasium.utils import seeding
    import gymnasium.envs.box2d.lunar_lander as ll

    obs, _ = env.reset(seed=seed)
    lander = env.unwrapped
    rng, _ = seeding.np_random(seed)
    w, h = ll.VIEWPORT_W / ll.SCALE, ll.VIEWPORT_H / ll.SCALE
    chunks = 11
    heights = rng.uniform(0, h / 2, size=chunks + 1)
    for i in range(chunks // 2 - 2, chunks // 2 + 3):
        heights[i] = h / 4
    smooth = [0.33 * (heights[i - 1] + heights[i] + heights[i + 1]) for i in range(chunks)]
    push = [rng.uniform(-ll.INITIAL_RANDOM, ll.INITIAL_RANDOM) for _ in range(2)]
    dispersion = [rng.uniform(-1.0, 1.0) for _ in range(2)]

    if rng.bit_generator.state != lander.np_random.bit_generator.state:
        raise RuntimeError(f"seed {seed}: the replayed draws are not the ones reset() made")
    edges = [f.shape.vertices for f in lander.moon.fixtures[1:]]
    ground = [edges[0][0][1]] + [e[1][1] for e in edges]
    if not np.array_equal(np.float32(ground), np.float32(smooth)):  # Box2D keeps vertices in float32
        raise RuntimeError(f"seed {seed}: the replayed terrain is not the env's ground")
    xs = [w / (chunks - 1) * i for i in range(chunks)]
    if (lander.helipad_x1, lander.helipad_x2) != (xs[chunks // 2 - 1], xs[chunks // 2 + 1]):
        raise RuntimeError(f"seed {seed}: helipad moved")
    return {
        "seed": seed,
        "terrain_height_after_helipad_fix": floats(heights),
        "smooth_y": floats(smooth),
        "initial_force": floats(push),
        "first_step_dispersion_uniforms": floats(dispersion),
        "reset_obs": floats(obs),
    }


def reset_obs_stats(env, bounds):
    seeds = seeds_of(bounds)
    obs = np.array([env.reset(seed=s)[0] for s in seeds], dtype=np.float64)
    return {
        "n_resets": len(seeds), "seeds": list(bounds),
        "min": floats(obs.min(0)), "max": floats(obs.max(0)), "mean": floats(obs.mean(0)), "std": floats(obs.std(0)),
    }


def env_document(continuous, reference_seeds, reset_seeds):
    env = make(continuous)
    env.reset(seed=reference_seeds[0])
    lander = env.unwrapped
    doc = {
        "id": env.spec.id,
        "kwargs": {"continuous": continuous},
        "max_episode_steps": env.spec.max_episode_steps,
        "reward_threshold": env.spec.reward_threshold,
        "gravity": float(lander.gravity),
        "enable_wind": bool(lander.enable_wind),
        "wind_power": float(lander.wind_power),
        "turbulence_power": float(lander.turbulence_power),
        "observation_space": space_of(env.observation_space),
        "action_space": space_of(env.action_space),
        "helipad_x1": float(lander.helipad_x1),
        "helipad_x2": float(lander.helipad_x2),
        "helipad_y": float(lander.helipad_y),
        "reset_reference": [reset_reference(env, s) for s in seeds_of(reference_seeds)],
        "reset_obs_stats": reset_obs_stats(env, reset_seeds),
    }
    env.close()
    return doc


def random_policy(continuous, seed):
    draws = random.Random(seed)
    if continuous:
        return lambda _obs: np.array([draws.uniform(-1, 1), draws.uniform(-1, 1)], dtype=np.float32)
    return lambda _obs: draws.randrange(4)


def episode(env, policy, seed):
    """(return, length, outcome) of one episode from reset(seed)."""
    obs, _ = env.reset(seed=seed)
    total, length = 0.0, 0
    while True:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += float(reward)
        length += 1
        if terminated:
            lander = env.unwrapped
            if not lander.lander.awake:
                outcome = "landed_at_rest"
            elif lander.game_over:
                outcome = "crashed"
            else:
                outcome = "out_of_bounds"
            return total, length, outcome
        if truncated:
            return total, length, "truncated"


def run_document(continuous, policy_name, bounds):
    from gymnasium.envs.box2d.lunar_lander import heuristic

    env = make(continuous)
    returns, lengths, outcomes = [], [], []
    for seed in seeds_of(bounds):
        if policy_name == "heuristic":
            policy = lambda obs: heuristic(env, obs)  # noqa: E731
        else:
            policy = random_policy(continuous, seed)
        r, n, outcome = episode(env, policy, seed)
        returns.append(r)
        lengths.append(n)
        outcomes.append(outcome)
    env.close()
    if policy_name == "heuristic":
        described = "heuristic (gymnasium.envs.box2d.lunar_lander.heuristic)"
    elif continuous:
        described = "random.Random(seed): [uniform(-1,1), uniform(-1,1)] as float32 each step"
    else:
        described = "random.Random(seed).randrange(4) each step"
    counts = {k: outcomes.count(k) for k in sorted(set(outcomes))}
    return {
        "seeds": list(bounds),
        "policy": described,
        "return": summary(returns),
        "length": summary(lengths),
        "mean_length": float(np.mean(lengths)),
        "frac_return_ge_200": sum(r >= LANDED for r in returns) / len(returns),
        "outcome_counts": counts,
        "returns": returns,
        "lengths": lengths,
        "outcomes": outcomes,
    }


def source_document():
    import gymnasium
    import gymnasium.envs.box2d.lunar_lander as ll

    path = Path(inspect.getsourcefile(ll))
    text = path.read_text()
    nodes = sorted(
        (n for n in ast.walk(ast.parse(text)) if hasattr(n, "lineno")),
        key=lambda n: (n.lineno, n.col_offset),
    )
    lines = {}
    for name, (kind, pattern) in SOURCE_FACTS.items():
        found = []
        for node in nodes:
            if isinstance(node, kind):
                head, *body = [part.strip() for part in ast.unparse(node).splitlines()]
                code = " ".join([head, "; ".join(body)]) if body else head
                if re.search(pattern, re.sub(r"\s+", "", code)) and code not in found:
                    found.append(code)
        if not found:
            raise RuntimeError(f"{path}: no {kind.__name__} matches {name} ({pattern})")
        lines[name] = found
    constants = {}
    for name in CONSTANTS:
        value = getattr(ll, name)
        constants[name] = [list(p) for p in value] if name == "LANDER_POLY" else value
    return {
        "source_file": str(path.relative_to(Path(gymnasium.__file__).parent)),
        "source_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "module_constants": constants,
        "source_lines": lines,
    }


def versions():
    found = {"python": platform.python_version()}
    for dist in ("gymnasium", "numpy", "Box2D", "pygame"):
        try:
            found[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            found[dist] = None
    return found


def build(args):
    source = source_document()
    return {
        "generator": "python/benches/lunarlander_stats.py",
        "versions": versions(),
        "gymnasium_version": versions()["gymnasium"],
        "source_file": source["source_file"],
        "source_sha256": source["source_sha256"],
        "module_constants": source["module_constants"],
        "source_lines": source["source_lines"],
        "env": {k: env_document(c, args.reference_seeds, args.reset_seeds) for k, c in VARIANTS.items()},
        "runs": {
            f"{k}_{p}": run_document(c, p, args.seeds)
            for k, c in VARIANTS.items()
            for p in ("heuristic", "random")
        },
        "std_ddof": 0,
    }


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=seed_range, default=(0, 99), help="episode seeds of each policy run, FIRST-LAST (default 0-99)")
    p.add_argument("--reference-seeds", type=seed_range, default=(0, 9), help="seeds of the reset references (default 0-9)")
    p.add_argument("--reset-seeds", type=seed_range, default=(1000, 1999), help="seeds of the reset observation statistics (default 1000-1999)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"where to write the JSON, '-' for stdout (default {DEFAULT_OUT.relative_to(REPO)})")
    return p.parse_args(argv)


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    doc = build(args)
    text = json.dumps(doc, indent=1) + "\n"
    if str(args.out) == "-":
        sys.stdout.write(text)
    else:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    for name, run in doc["runs"].items():
        print(
            f"{name:<22} seeds {run['seeds'][0]}-{run['seeds'][1]}: mean return {run['return']['mean']:8.1f}, "
            f"landed (return >= 200) {run['frac_return_ge_200']:.2f}, mean length {run['mean_length']:6.1f}, "
            f"{run['outcome_counts']}",
            file=sys.stderr,
        )
    if str(args.out) != "-":
        print(f"wrote {args.out} ({len(text) / 1024:.1f} KiB)", file=sys.stderr)


if __name__ == "__main__":
    main()
