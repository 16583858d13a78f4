"""drl from Python: its envs as Gymnasium envs and vector envs, and its
agents trained from Python.

    import drl
    env = drl.make("CartPole-v1")                 # a gymnasium.Env
    envs = drl.make_vec("CartPole-v1", 16)        # a gymnasium.vector.VectorEnv
    run = drl.train("ppo", env="CartPole-v1", steps=50_000, seed=1)
    policy = drl.load(run)
    action = policy.act(env.reset(seed=0)[0])
"""

from . import _drl
from .envs import DrlEnv, DrlVectorEnv, make, make_vec
from .training import Policy, load, register, train


def env_ids():
    """The ids of every env drl has (built in and registered)."""
    return list(_drl.env_ids())


__all__ = ["DrlEnv", "DrlVectorEnv", "Policy", "env_ids", "load", "make", "make_vec",
           "register", "train"]
