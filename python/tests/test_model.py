"""drl.PPO, drl.DQN, ... as SB3's models: learn again and again, batched
predict, save and load in a new process (without the env), parameters as
arrays, evaluate_policy, verbosity; errors name what is wrong."""

import csv
import json
import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest

import drl
from conftest import Corridor


def run_python(code, cwd):
    """Runs `code` in a fresh Python process; its stdout."""
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout


def observations(env_id, n, seed=0):
    """`n` observations met along a random walk in `env_id`."""
    env = drl.make(env_id)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    batch = []
    while len(batch) < n:
        batch.append(obs)
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, _ = env.reset()
    return np.stack(batch)


def episodes(run_dir):
    """metrics.csv's rows without the wall time."""
    with open(run_dir / "metrics.csv") as f:
        return [row[:1] + row[2:] for row in csv.reader(f)]


def test_ppo_on_cartpole_saved_loads_in_a_fresh_process_and_predicts_a_batch_as_the_model(
        scratch):
    model = drl.PPO("MlpPolicy", "CartPole-v1", seed=3)
    assert model.learn(20_000) is model
    assert model.num_timesteps >= 20_000
    batch = observations("CartPole-v1", 8)
    actions, state = model.predict(batch, deterministic=True)
    assert state is None and actions.shape == (8,) and actions.dtype == np.int64
    one_by_one = [int(model.predict(obs)[0]) for obs in batch]
    assert actions.tolist() == one_by_one
    path = model.save("ppo_cartpole")
    assert path.name == "ppo_cartpole.zip" and path.exists()
    np.save("batch.npy", batch)
    out = run_python("""
        import json, numpy as np, drl
        model = drl.PPO.load("ppo_cartpole")
        actions, _ = model.predict(np.load("batch.npy"), deterministic=True)
        print(json.dumps({"actions": actions.tolist(), "steps": model.num_timesteps}))
    """, scratch)
    loaded = json.loads(out)
    assert loaded == {"actions": actions.tolist(), "steps": model.num_timesteps}
    # The policy learned: its greedy episodes are long.
    mean, _ = drl.evaluate_policy(model, drl.make("CartPole-v1"), n_eval_episodes=3)
    assert mean > 150, mean


@pytest.mark.parametrize("name, env_id, steps", [
    ("PPO", "CartPole-v1", 4_096), ("A2C", "CartPole-v1", 2_000), ("DQN", "CartPole-v1", 2_000),
    ("SAC", "Pendulum-v1", 600), ("TD3", "Pendulum-v1", 600), ("DDPG", "Pendulum-v1", 600)])
def test_sb3s_script_runs_unchanged_but_for_the_class_name(scratch, name, env_id, steps):
    cls = getattr(drl, name)
    model = cls("MlpPolicy", env_id, seed=1, verbose=0)
    # SB3's eval_freq counts vector steps: twice in the run.
    model.learn(steps, callback=drl.callbacks.EvalCallback(
        eval_freq=steps // 2 // model.n_envs, n_eval_episodes=1, best_model_save_path="best",
        log_path="logs"))
    assert (scratch / "best" / "best_model.zip").exists()
    assert (scratch / "logs" / "evaluations.npz").exists()
    model.save(f"{name}_model")
    batch = observations(env_id, 8)
    np.save("batch.npy", batch)
    out = run_python(f"""
        import json, numpy as np, drl
        model = drl.{name}.load("{name}_model")
        actions, _ = model.predict(np.load("batch.npy"), deterministic=True)
        print(json.dumps(actions.tolist()))
    """, scratch)
    actions, _ = model.predict(batch, deterministic=True)
    assert json.loads(out) == actions.tolist()
    mean, std = drl.evaluate_policy(model, env_id, n_eval_episodes=2)
    assert np.isfinite(mean) and std >= 0


def test_learn_then_learn_more_without_reset_gives_the_numbers_of_one_learn(scratch):
    # The learning rate anneals over total_timesteps, given up front.
    first = drl.PPO("CartPole-v1", seed=5, total_timesteps=4096)
    first.learn(2048).learn(2048, reset_num_timesteps=False)
    whole = drl.PPO("CartPole-v1", seed=5, total_timesteps=4096)
    whole.learn(4096)
    assert first.num_timesteps == whole.num_timesteps == 4096
    assert first.run_dir != whole.run_dir
    assert episodes(first.run_dir) == episodes(whole.run_dir)
    a, b = first.get_parameters(), whole.get_parameters()
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_dqn_continues_its_replay_buffer_and_exploration_across_learns(scratch):
    settings = dict(seed=2, total_timesteps=3000, learning_starts=500, train_freq=50,
                    net_arch=[32], exploration_fraction=0.5)
    first = drl.DQN("CartPole-v1", **settings)
    first.learn(1500).learn(1500, reset_num_timesteps=False)
    whole = drl.DQN("CartPole-v1", **settings).learn(3000)
    assert episodes(first.run_dir) == episodes(whole.run_dir)
    a, b = first.get_parameters(), whole.get_parameters()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_a_new_learn_continues_the_policy_with_its_counters_at_zero(scratch):
    model = drl.PPO("CartPole-v1", seed=1).learn(2048)
    trained = model.get_parameters()
    model.learn(256)
    assert model.num_timesteps == 256
    # The networks went on from the trained ones (one more rollout's update).
    after = model.get_parameters()
    assert any(not np.array_equal(trained[n], after[n]) for n in trained)
    fresh = drl.PPO("CartPole-v1", seed=1).learn(256).get_parameters()
    assert any(not np.array_equal(fresh[n], after[n]) for n in trained)


@pytest.mark.parametrize("algo, settings, steps", [
    (drl.DQN, dict(learning_starts=300, train_freq=10, net_arch=[32],
                   exploration_fraction=0.3), 3000),
    (drl.PPO, dict(num_envs=2, num_steps=64, net_arch=[32], ent_coef=0.01), 6144),
])
def test_a_gymnasium_env_written_here_trains_and_its_model_loads_in_a_new_process_without_it(
        scratch, algo, settings, steps):
    model = algo(Corridor(), seed=1, **settings).learn(steps)
    cells = np.arange(5, dtype=np.float32).reshape(5, 1)
    greedy, _ = model.predict(cells)
    assert greedy.tolist() == [1, 1, 1, 1, 1], "the greedy policy walks right"
    model.save("corridor")
    out = run_python(f"""
        import json, numpy as np, drl
        model = drl.{algo.__name__}.load("corridor.zip")
        actions, _ = model.predict(np.arange(5, dtype=np.float32).reshape(5, 1))
        print(json.dumps([model.env_id, actions.tolist()]))
        try:
            model.learn(100)
        except ValueError as e:
            print("refused:", e)
    """, scratch)
    first, refusal = out.splitlines()
    env_id, actions = json.loads(first)
    assert actions == greedy.tolist() and env_id == model.env_id
    assert refusal.startswith("refused:") and "env=" in refusal
    # Given the env again, it trains on.
    again = algo.load("corridor", env=Corridor())
    again.learn(steps // 4, reset_num_timesteps=False)
    assert again.num_timesteps >= model.num_timesteps + steps // 4


def test_a_loaded_model_of_a_drl_env_trains_on_without_env(scratch):
    model = drl.PPO("CartPole-v1", seed=4, total_timesteps=4096).learn(2048)
    model.save("half")
    whole = drl.PPO("CartPole-v1", seed=4, total_timesteps=4096).learn(4096)
    loaded = drl.PPO.load("half")
    loaded.learn(2048, reset_num_timesteps=False)
    a, b = loaded.get_parameters(), whole.get_parameters()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_parameters_are_numpy_arrays_that_set_parameters_takes_back(scratch):
    trained = drl.PPO("CartPole-v1", seed=1).learn(2048)
    params = trained.get_parameters()
    assert all(isinstance(v, np.ndarray) for v in params.values())
    assert params["actor.0.weight"].shape == (64, 4)
    assert params["actor.0.weight"].dtype == np.float32
    other = drl.PPO("CartPole-v1", seed=9)
    batch = observations("CartPole-v1", 16, seed=3)
    other.set_parameters(params)
    np.testing.assert_array_equal(other.predict(batch)[0], trained.predict(batch)[0])
    for name, value in other.get_parameters().items():
        np.testing.assert_array_equal(value, params[name], err_msg=name)
    # From a saved model's file, and only some of them.
    trained.save("trained")
    third = drl.PPO("CartPole-v1", seed=7)
    third.set_parameters("trained.zip")
    np.testing.assert_array_equal(third.predict(batch)[0], trained.predict(batch)[0])
    zeros = {name: np.zeros_like(v) for name, v in params.items() if name.startswith("critic.")}
    third.set_parameters(zeros, exact_match=False)
    assert not third.get_parameters()["critic.0.weight"].any()
    # A trained model's parameters set: its next learn continues from them.
    trained.set_parameters(zeros, exact_match=False)
    trained.learn(256, reset_num_timesteps=False)
    assert trained.num_timesteps == 2048 + 256
    with pytest.raises(ValueError, match="actor.0.weigth.*actor.0.weight"):
        other.set_parameters({"actor.0.weigth": params["actor.0.weight"]}, exact_match=False)
    with pytest.raises(ValueError, match="shape"):
        other.set_parameters({"actor.0.weight": np.zeros((3, 3))}, exact_match=False)
    with pytest.raises(ValueError, match="missing"):
        other.set_parameters(zeros)
    with pytest.raises(ValueError, match="finite"):
        other.set_parameters({"actor.0.bias": np.full(64, np.nan)}, exact_match=False)


def test_predict_takes_one_observation_or_a_batch_greedy_or_drawn(scratch):
    model = drl.PPO("Pendulum-v1", seed=1)
    batch = observations("Pendulum-v1", 6)
    actions, _ = model.predict(batch)
    assert actions.shape == (6, 1) and actions.dtype == np.float32
    assert (np.abs(actions) <= 2.0).all(), "clipped to the action space"
    one, _ = model.predict(batch[0])
    assert one.shape == (1,)
    np.testing.assert_array_equal(one, actions[0])
    drawn = [model.predict(batch, deterministic=False)[0] for _ in range(3)]
    assert not np.array_equal(drawn[0], drawn[1]), "drawn actions differ"
    np.testing.assert_array_equal(model.predict(batch)[0], actions), "greedy ones do not"
    with pytest.raises(ValueError, match="shape"):
        model.predict(np.zeros(5))
    # A discrete action drawn from DQN's exploration.
    dqn = drl.DQN("CartPole-v1", seed=1)
    assert dqn.predict(observations("CartPole-v1", 4), deterministic=False)[0].shape == (4,)


def test_evaluate_policy_returns_sb3_s_shapes_on_envs_and_vector_envs(scratch):
    model = drl.PPO("CartPole-v1", seed=2).learn(4096)
    mean, std = drl.evaluate_policy(model, drl.make("CartPole-v1"), n_eval_episodes=4)
    assert isinstance(mean, float) and isinstance(std, float)
    rewards, lengths = drl.evaluate_policy(model, "CartPole-v1", n_eval_episodes=5,
                                           return_episode_rewards=True)
    assert len(rewards) == len(lengths) == 5
    assert rewards == [float(n) for n in lengths], "CartPole pays 1 a step"
    for mode in (gym.vector.AutoresetMode.NEXT_STEP, gym.vector.AutoresetMode.SAME_STEP):
        rewards, lengths = drl.evaluate_policy(model, drl.make_vec("CartPole-v1", 3,
                                                                   autoreset_mode=mode),
                                               n_eval_episodes=7, return_episode_rewards=True)
        assert len(rewards) == 7 and rewards == [float(n) for n in lengths], mode
    calls = []
    drl.evaluate_policy(model, "CartPole-v1", n_eval_episodes=1, callback=lambda l, g:
                        calls.append(l["reward"]))
    assert calls and all(r == 1.0 for r in calls)
    with pytest.raises(AssertionError, match="below threshold"):
        drl.evaluate_policy(model, "CartPole-v1", n_eval_episodes=2, reward_threshold=1e9)


def test_verbose_0_is_silent_1_prints_progress_and_summary_2_the_updates(scratch, capsys):
    drl.PPO("CartPole-v1", seed=1, verbose=0).learn(2048)
    assert capsys.readouterr().out == ""
    drl.PPO("CartPole-v1", seed=1, verbose=1).learn(2048)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("ppo on CartPole-v1: training to step 2,048")
    assert any(line.startswith("step ") and "steps/s" in line for line in out)
    assert out[-1].startswith("done: step 2,048") and "episodes" in out[-1]
    assert not any(line.startswith("update at step") for line in out)
    drl.PPO("CartPole-v1", seed=1, verbose=2).learn(512)
    out = capsys.readouterr().out
    assert "update at step 256: " in out and "policy_loss=" in out


def test_the_progress_bar_is_tqdm_s_when_installed_else_the_progress_line(scratch, capsys,
                                                                        monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm", None)
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)
    drl.PPO("CartPole-v1", seed=1).learn(2048, progress_bar=True)
    out = capsys.readouterr().out.splitlines()
    assert out and all(line.startswith("step ") for line in out)

    class Bar:
        made = []

        def __init__(self, total, initial, **kwargs):
            self.total, self.n, self.closed = total, initial, False
            Bar.made.append(self)

        def update(self, k):
            self.n += k

        def write(self, text):
            print(text)

        def close(self):
            self.closed = True

    import types
    fake = types.ModuleType("tqdm.auto")
    fake.tqdm = Bar
    monkeypatch.setitem(sys.modules, "tqdm", types.ModuleType("tqdm"))
    monkeypatch.setitem(sys.modules, "tqdm.auto", fake)
    drl.PPO("CartPole-v1", seed=1).learn(2048, progress_bar=True)
    (bar,) = Bar.made
    assert bar.total == 2048 and bar.n == 2048 and bar.closed
    assert capsys.readouterr().out == ""


def test_the_logger_and_episode_buffer_hold_the_last_values(scratch):
    model = drl.DQN("CartPole-v1", seed=1, learning_starts=200, train_freq=10)
    model.learn(3000)
    values = model.logger.name_to_value
    assert values["time/total_timesteps"] == 3000
    assert "train/loss" in values and "rollout/exploration_rate" in values
    assert values["rollout/ep_rew_mean"] > 0 and values["time/fps"] > 0
    buffer = model.ep_info_buffer
    assert 0 < len(buffer) <= 100 and set(buffer[0]) == {"r", "l", "t"}
    assert values["rollout/ep_len_mean"] == pytest.approx(np.mean([e["l"] for e in buffer]))


def test_tensorboard_log_keeps_each_fresh_run_in_a_numbered_directory(scratch):
    model = drl.A2C("CartPole-v1", seed=1, tensorboard_log="tb")
    model.learn(1000).learn(1000, reset_num_timesteps=False)
    assert model.run_dir == scratch / "tb" / "A2C_1"
    model.learn(1000, tb_log_name="again")
    assert model.run_dir == scratch / "tb" / "again_1"
    for run in ("A2C_1", "again_1"):
        assert any((scratch / "tb" / run / "tensorboard").iterdir())


def test_every_algorithm_is_a_model_by_name(scratch):
    model = drl.Model("reinforce", "CartPole-v1", seed=1).learn(1000)
    assert model.algo == "reinforce" and model.num_timesteps >= 1000
    sac = drl.SAC("Pendulum-v1", seed=1, learning_starts=100)
    assert sac.predict(np.zeros(3))[0].shape == (1,)
    td3 = drl.TD3("Pendulum-v1", seed=1)
    assert td3.hyperparameters["policy_frequency"] == 2
    mappo = drl.Model("mappo", "MPE/simple_spread-v3", seed=1)
    obs = np.zeros(mappo.observation_space.shape, dtype=np.float32)
    assert mappo.predict(obs)[0].shape == mappo.action_space.shape


def test_bad_arguments_are_errors_that_name_them(scratch):
    with pytest.raises(ValueError, match="learning_rat.*learning_rate"):
        drl.PPO("CartPole-v1", learning_rat=1e-3)
    with pytest.raises(ValueError, match="learning_rate"):
        drl.PPO("CartPole-v1", learning_rate=-1.0)
    with pytest.raises(ValueError, match="net_arch"):
        drl.PPO("CartPole-v1", policy_kwargs={"net_arch": [0]})
    with pytest.raises(ValueError, match="unknown env"):
        drl.PPO("CartPole-v9")
    with pytest.raises(TypeError, match="give the env"):
        drl.PPO("MlpPolicy")
    with pytest.raises(ValueError, match="policy argument"):
        drl.PPO("LstmPolicy", "CartPole-v1")
    with pytest.raises(ValueError, match="continuous"):
        drl.DQN("Pendulum-v1")
    with pytest.raises(ValueError, match="verbose"):
        drl.PPO("CartPole-v1", verbose=3)
    with pytest.raises(ValueError, match="total_timesteps"):
        drl.PPO("CartPole-v1").learn(0)
    drl.DQN("CartPole-v1").save("dqn")
    with pytest.raises(ValueError, match="holds a dqn model"):
        drl.PPO.load("dqn")
    assert drl.Model.load("dqn.zip").algo == "dqn"
    with pytest.raises(FileNotFoundError):
        drl.PPO.load("nothing-here")
    (scratch / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a saved drl model"):
        drl.PPO.load("junk.zip")
    with pytest.raises(ValueError, match="other spaces"):
        drl.DQN.load("dqn", env="Acrobot-v1")


def test_load_takes_new_hyperparameters_and_set_env_a_new_env(scratch):
    drl.PPO("CartPole-v1", seed=1).learn(512).save("m")
    loaded = drl.PPO.load("m", learning_rate=1e-4)
    loaded.learn(256, reset_num_timesteps=False)
    assert loaded.num_timesteps == 768
    assert loaded.hyperparameters["learning_rate"] == 1e-4
    with pytest.raises(ValueError, match="learning_rat"):
        drl.PPO.load("m", learning_rat=1e-4)
    model = drl.DQN(Corridor(), seed=1, learning_starts=100, train_freq=10).learn(500)
    model.set_env(Corridor)
    model.learn(300, reset_num_timesteps=False)
    assert model.num_timesteps == 800
    with pytest.raises(ValueError, match="other spaces"):
        model.set_env("CartPole-v1")


def test_a_model_makes_only_the_envs_it_steps_once_for_all_its_learns(scratch):
    made = []

    class Counted(Corridor):
        def __init__(self):
            super().__init__()
            made.append(self)

    dqn = drl.DQN(Counted, seed=1, learning_starts=50)
    dqn.learn(300)
    dqn.learn(300, reset_num_timesteps=False)
    assert len(made) == 1
    made.clear()
    ppo = drl.PPO(Counted, seed=1, num_envs=3, num_steps=32, num_minibatches=2)
    ppo.learn(96)
    ppo.learn(96, reset_num_timesteps=False)
    assert len(made) == 3
    # An evaluation during training steps one more env of its own.
    made.clear()
    ppo.learn(96, reset_num_timesteps=False,
              callback=drl.callbacks.EvalCallback(eval_freq=32, n_eval_episodes=1))
    assert len(made) == 1


class MultiIdentity(gym.Env):
    """SB3's IdentityEnvMultiDiscrete(3), observed one-hot: reward 1 when
    the action repeats the state (a fresh one each step), 100 steps."""

    def __init__(self):
        self.action_space = gym.spaces.MultiDiscrete([3, 3])
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(6,), dtype=np.float32)
        self.state, self.t = np.zeros(2, dtype=np.int64), 0

    def _obs(self):
        obs = np.zeros(6, dtype=np.float32)
        obs[self.state[0]] = obs[3 + self.state[1]] = 1.0
        return obs

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.state, self.t = self.np_random.integers(3, size=2), 0
        return self._obs(), {}

    def step(self, action):
        reward = float(np.array_equal(np.asarray(action), self.state))
        self.state, self.t = self.np_random.integers(3, size=2), self.t + 1
        return self._obs(), reward, False, self.t >= 100, {}


@pytest.mark.parametrize("cls", [drl.PPO, drl.A2C])
def test_a_multi_discrete_action_space_trains_as_in_sb3s_test(scratch, cls):
    model = cls(MultiIdentity(), seed=1, gamma=0.5)
    model.learn(3_000)
    env = MultiIdentity()
    env.reset(seed=5)
    drl.evaluate_policy(model, env, n_eval_episodes=20, reward_threshold=90)
    obs, _ = env.reset()
    assert model.predict(obs)[0].shape == (2,)
    assert model.predict(np.stack([obs] * 4))[0].shape == (4, 2)
