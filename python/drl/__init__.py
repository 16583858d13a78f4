"""drl from Python: its envs as Gymnasium envs and vector envs, and its
agents as Stable-Baselines3-shaped models.

    import drl
    env = drl.make("CartPole-v1")                 # a gymnasium.Env
    env = gymnasium.make("drl/CartPole-v1")       # the same, through Gymnasium's registry
    envs = drl.make_vec("CartPole-v1", 16)        # a gymnasium.vector.VectorEnv
    model = drl.PPO("CartPole-v1", seed=1).learn(50_000)
    actions, _ = model.predict(observations)      # one observation or a batch
    model.save("ppo_cartpole")                    # drl.PPO.load("ppo_cartpole")
    mean, std = drl.evaluate_policy(model, env, n_eval_episodes=10)
    run = drl.train("ppo", env="CartPole-v1", steps=50_000, seed=1)   # a run directory
"""

from . import _drl
from . import callbacks
from .envs import DrlEnv, DrlVectorEnv, gymnasium_id, make, make_vec, register_with_gymnasium
from .evaluation import evaluate_policy
from .model import A2C, DDPG, DQN, PPO, SAC, TD3, Model
from .training import Policy, load, register, train


register_with_gymnasium()


def env_ids():
    """The ids of every env drl has (built in and registered)."""
    return list(_drl.env_ids())


__all__ = ["A2C", "DDPG", "DQN", "DrlEnv", "DrlVectorEnv", "Model", "PPO", "Policy", "SAC", "TD3",
           "callbacks", "env_ids", "evaluate_policy", "gymnasium_id", "load", "make", "make_vec",
           "register", "train"]
