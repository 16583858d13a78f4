"""drl.callbacks as SB3's: a custom callback sees every event and stops
the run; EvalCallback keeps the best model and the evaluation log, with
SB3's stopping rules; CheckpointCallback saves models that load."""

import numpy as np
import pytest

import drl
from drl.callbacks import (BaseCallback, CallbackList, CheckpointCallback, EvalCallback,
                           StopTrainingOnMaxEpisodes, StopTrainingOnNoModelImprovement,
                           StopTrainingOnRewardThreshold)


class StopAtReward(BaseCallback):
    """Stops once the last 10 episodes' mean return reaches `threshold`."""

    def __init__(self, threshold):
        super().__init__()
        self.threshold = threshold
        self.returns = []
        self.events = []
        self.steps_seen = []

    def _on_training_start(self):
        self.events.append(("start", self.num_timesteps, self.locals["total_timesteps"]))

    def _on_rollout_end(self):
        self.events.append(("rollout_end", self.num_timesteps))

    def _on_step(self):
        self.steps_seen.append(self.num_timesteps)
        for info in self.locals["infos"]:
            if "episode" in info:
                self.returns.append(info["episode"]["r"])
        return not (len(self.returns) >= 10 and np.mean(self.returns[-10:]) >= self.threshold)

    def _on_training_end(self):
        self.events.append(("end", self.num_timesteps))


def test_a_custom_callback_stops_the_run_at_a_reward_threshold(scratch):
    model = drl.PPO("CartPole-v1", seed=1)
    callback = StopAtReward(150.0)
    model.learn(100_000, callback=callback)
    assert np.mean(callback.returns[-10:]) >= 150.0
    assert model.num_timesteps < 100_000, "stopped early"
    assert model.num_timesteps == callback.steps_seen[-1], "right after the step that stopped it"
    # One call per vector step of 8 envs, each seeing the model's count.
    assert callback.steps_seen[:3] == [8, 16, 24]
    assert callback.n_calls == len(callback.steps_seen)
    assert callback.events[0][:2] == ("start", 0) and callback.events[0][2] >= 100_000
    # drl reports its updates every 100 env steps or so (once per rollout
    # of a learner with longer ones): each report is a rollout's end.
    ends = [e[1] for e in callback.events if e[0] == "rollout_end"]
    assert len(ends) >= model.num_timesteps // 1000 and ends == sorted(set(ends))
    assert callback.events[-1] == ("end", model.num_timesteps)
    # The returns it saw are the run's own episodes.
    assert [e["r"] for e in model.ep_info_buffer][-10:] == callback.returns[-10:]


def test_a_function_and_a_list_are_callbacks_too(scratch):
    calls = []

    def every_step(locals_, globals_):
        calls.append(len(locals_["infos"]))
        return len(calls) < 50

    episodes = StopTrainingOnMaxEpisodes(max_episodes=10_000)
    drl.PPO("CartPole-v1", seed=1).learn(10_000, callback=[every_step, episodes])
    assert len(calls) == 50
    assert episodes.n_episodes == sum(calls)


def test_eval_callback_writes_the_best_model_and_the_evaluation_log(scratch):
    model = drl.PPO("CartPole-v1", seed=2)
    stop = StopTrainingOnRewardThreshold(reward_threshold=200, verbose=1)
    evaluation = EvalCallback(drl.make("CartPole-v1"), callback_on_new_best=stop,
                              n_eval_episodes=3, eval_freq=256, best_model_save_path="best",
                              log_path="logs", verbose=0)
    model.learn(60_000, callback=evaluation)
    assert evaluation.best_mean_reward >= 200 and model.num_timesteps < 60_000
    assert model.num_timesteps == evaluation.evaluations_timesteps[-1]
    log = np.load("logs/evaluations.npz")
    assert log["timesteps"].tolist() == evaluation.evaluations_timesteps
    assert log["timesteps"][0] == 256 * 8
    assert log["results"].shape == (len(log["timesteps"]), 3)
    assert log["ep_lengths"].shape == (len(log["timesteps"]), 1)
    assert log["results"].mean(axis=1).max() == pytest.approx(evaluation.best_mean_reward)
    assert evaluation.last_mean_reward == pytest.approx(log["results"][-1].mean())
    best = drl.PPO.load("best/best_model.zip")
    best_step = int(log["timesteps"][log["results"].mean(axis=1).argmax()])
    assert best.num_timesteps == best_step
    # The best model is the evaluated policy: its greedy actions are the
    # model's (the run stopped at its best).
    obs = np.random.default_rng(0).normal(size=(16, 4)).astype(np.float32) * 0.1
    np.testing.assert_array_equal(best.predict(obs)[0], model.predict(obs)[0])
    assert model.logger.name_to_value["eval/mean_reward"] == pytest.approx(
        evaluation.last_mean_reward)


def test_no_model_improvement_stops_after_the_evaluations_it_allows(scratch):
    model = drl.PPO("CartPole-v1", seed=3, learning_rate=1e-9)
    rule = StopTrainingOnNoModelImprovement(max_no_improvement_evals=1, min_evals=1)
    evaluation = EvalCallback(None, callback_after_eval=rule, n_eval_episodes=2, eval_freq=32,
                              verbose=0)
    model.learn(50_000, callback=evaluation)
    assert model.num_timesteps < 50_000
    assert rule.no_improvement_evals == 2
    assert len(evaluation.evaluations_timesteps) >= 4


def test_checkpoint_callback_saves_models_that_load(scratch):
    saves = CheckpointCallback(save_freq=128, save_path="ckpt", name_prefix="ppo")
    model = drl.PPO("CartPole-v1", seed=1)
    model.learn(5000, callback=CallbackList([saves]))
    # Every 128 vector steps of 8 envs: 1,024 env steps, four rollouts.
    names = sorted(p.name for p in (scratch / "ckpt").iterdir())
    assert names == [f"ppo_{n}_steps.zip" for n in (1024, 2048, 3072, 4096, 5120)]
    loaded = drl.PPO.load("ckpt/ppo_2048_steps.zip")
    assert loaded.num_timesteps == 2048
    loaded.learn(256, reset_num_timesteps=False)
    assert loaded.num_timesteps == 2048 + 256


def test_an_exception_in_a_callback_is_raised_by_learn(scratch):
    class Broken(BaseCallback):
        def _on_step(self):
            if self.n_calls == 5:
                raise ArithmeticError("from the callback")
            return True

    model = drl.PPO("CartPole-v1", seed=1)
    with pytest.raises(ArithmeticError, match="from the callback"):
        model.learn(2048, callback=Broken())
    # Failed before its first checkpoint: the model is as it was.
    assert model.num_timesteps == 0 and model.run_dir is None
    # It is usable afterwards, and refuses use from inside learn.
    model.learn(256)
    assert model.num_timesteps == 256

    class Predicts(BaseCallback):
        def _on_step(self):
            self.model.predict(np.zeros(4))
            return True

    with pytest.raises(RuntimeError, match="inside one of its callbacks"):
        model.learn(256, callback=Predicts())


def test_eval_callback_refuses_what_drl_cannot_do(scratch):
    with pytest.raises(ValueError, match="greedy"):
        EvalCallback(None, deterministic=False)
    model = drl.PPO("CartPole-v1")
    with pytest.raises(ValueError, match="spaces"):
        model.learn(256, callback=EvalCallback(drl.make("Pendulum-v1")))
    with pytest.raises(ValueError, match="one EvalCallback"):
        model.learn(256, callback=[EvalCallback(None), EvalCallback(None)])
    with pytest.raises(ValueError, match="EvalCallback"):
        model.learn(256, callback=StopTrainingOnRewardThreshold(1.0))
