"""drl.make: Gymnasium's env checker passes, and every exact port gives
gymnasium.make's observations, rewards and flags for the same seeds and
actions."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import drl
from conftest import CLASSIC


@pytest.mark.parametrize("env_id", CLASSIC)
def test_the_env_checker_passes(env_id):
    env = drl.make(env_id, render_mode="rgb_array")
    check_env(env, skip_render_check=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0, "the picture is not blank"


@pytest.mark.parametrize("env_id", CLASSIC)
@pytest.mark.parametrize("seed", [0, 1, 123])
def test_the_same_seed_and_actions_give_gymnasiums_episode(env_id, seed):
    ours, theirs = drl.make(env_id), gym.make(env_id)
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    actions = theirs.action_space
    actions.seed(seed)
    a, _ = ours.reset(seed=seed)
    b, _ = theirs.reset(seed=seed)
    np.testing.assert_array_equal(a, b)
    for t in range(300):
        action = actions.sample()
        a, ra, ta, ua, _ = ours.step(action)
        b, rb, tb, ub, _ = theirs.step(action)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6, err_msg=f"{env_id} step {t}")
        assert (ta, ua) == (tb, ub), f"{env_id} step {t}"
        assert ra == pytest.approx(rb, rel=1e-6, abs=1e-6), f"{env_id} step {t}"
        if ta or ua:
            a, _ = ours.reset()
            b, _ = theirs.reset()
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)


@pytest.mark.parametrize("env_id", ["LunarLander-v3", "LunarLanderContinuous-v3",
                                    "MinAtar/Breakout-v1", "MinAtar/SpaceInvaders-v1",
                                    "GridWorld-5x5", "FourRooms-v0"])
def test_the_other_envs_pass_the_checker_and_draw(env_id):
    env = drl.make(env_id, render_mode="rgb_array")
    check_env(env, skip_render_check=False)
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32
    assert env.render().shape[2] == 3


def test_bad_input_is_a_value_error_with_drls_message():
    with pytest.raises(ValueError, match="unknown env"):
        drl.make("CartPole-v9")
    env = drl.make("CartPole-v1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(5)
    with pytest.raises(ValueError):
        drl.make("CartPole-v1", render_mode="human")


def test_options_are_gymnasium_keyword_arguments():
    env = drl.make("LunarLander-v3", continuous=True)
    assert isinstance(env.action_space, gym.spaces.Box)
    assert "CartPole-v1" in drl.env_ids()


@pytest.mark.parametrize("game", ["Breakout", "SpaceInvaders", "Freeway", "Asterix", "Seaquest"])
@pytest.mark.parametrize("seed", [0, 1, 5])
def test_minatar_gives_the_packages_episodes(game, seed):
    """The `minatar` package's Gymnasium envs (sticky actions 0.1, minimal
    action set): the same seeds and actions give the same frames, rewards
    and flags; drl's observation is the package's `[10, 10, C]` state as
    `[C, 10, 10]` float32 (the layout its CNN reads)."""
    minatar_gym = pytest.importorskip("minatar.gym")
    env_id = f"MinAtar/{game}-v1"
    if env_id not in gym.registry:
        minatar_gym.register_envs()
    ours, theirs = drl.make(env_id), gym.make(env_id)
    assert ours.action_space == theirs.action_space
    as_ours = lambda frame: np.transpose(frame, (2, 0, 1)).astype(np.float32)
    a, _ = ours.reset(seed=seed)
    b, _ = theirs.reset(seed=seed)
    np.testing.assert_array_equal(a, as_ours(b))
    actions = np.random.default_rng(seed).integers(0, theirs.action_space.n, 500)
    for t, action in enumerate(actions):
        a, ra, ta, ua, _ = ours.step(int(action))
        b, rb, tb, ub, _ = theirs.step(int(action))
        np.testing.assert_array_equal(a, as_ours(b), err_msg=f"{game} step {t}")
        assert (ra, ta, ua) == (rb, tb, ub), f"{game} step {t}"
        if ta or ua:
            a, _ = ours.reset()
            b, _ = theirs.reset()
            np.testing.assert_array_equal(a, as_ours(b))


def test_an_env_used_from_another_thread_is_a_runtime_error_not_a_panic():
    import threading

    import drl.pettingzoo

    envs = [drl.make("CartPole-v1"), drl.make_vec("CartPole-v1", 2),
            drl.pettingzoo.parallel_env("MPE/simple_spread-v3")]
    for env in envs:
        env.reset(seed=1)
    errors = []

    def use_them():
        for env, call in zip(envs, [lambda e: e.step(0), lambda e: e.step([0, 0]),
                                    lambda e: e.reset(seed=2)]):
            try:
                call(env)
                errors.append(None)
            except BaseException as e:  # noqa: BLE001 - PanicException is a BaseException
                errors.append(e)

    thread = threading.Thread(target=use_them)
    thread.start()
    thread.join()
    for error in errors:
        assert type(error) is RuntimeError, repr(error)
        assert "another thread" in str(error) and "\n" not in str(error)
    # The thread that made them still steps them.
    envs[0].step(0)


def test_drl_envs_are_in_gymnasiums_registry_under_the_drl_namespace():
    env = gym.make("drl/CartPole-v1")
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=3)
    direct, _ = drl.make("CartPole-v1").reset(seed=3)
    assert np.array_equal(obs, direct)
    assert drl.gymnasium_id("MinAtar/Breakout-v1") in gym.registry
    assert not any(name.startswith("drl/MPE") for name in gym.registry)
    envs = gym.make_vec("drl/CartPole-v1", num_envs=2, vectorization_mode="sync")
    batch, _ = envs.reset(seed=1)
    assert batch.shape == (2, 4)
    # The spec names the time limit and the threshold; drl's own limit and
    # Gymnasium's TimeLimit end the episode at the same step.
    spec = gym.spec("drl/CartPole-v1")
    assert (spec.max_episode_steps, spec.reward_threshold) == (500, 475.0)
    env = gym.make("drl/MountainCar-v0")
    env.reset(seed=0)
    for step in range(1, 201):
        _, _, terminated, truncated, _ = env.step(1)
        if terminated or truncated:
            break
    assert (step, truncated) == (200, True)


@pytest.mark.parametrize("env_id, kwargs", [("FrozenLake-v1", {}), ("FrozenLake-v1", {"is_slippery": False}),
                                            ("FrozenLake8x8-v1", {}), ("CliffWalkingSlippery-v1", {}),
                                            ("Taxi-v4", {}), ("Taxi-v4", {"is_rainy": True})])
def test_the_toy_text_envs_are_gymnasiums_with_integer_observations(env_id, kwargs):
    ours, theirs = drl.make(env_id, **kwargs), gym.make(env_id, **kwargs)
    check_env(ours)
    assert ours.observation_space == theirs.observation_space
    rng = np.random.default_rng(3)
    for seed in [0, 5]:
        a, _ = ours.reset(seed=seed)
        b, _ = theirs.reset(seed=seed)
        assert a == b and isinstance(a, int)
        for _ in range(60):
            action = int(rng.integers(ours.action_space.n))
            got, want = ours.step(action), theirs.step(action)
            assert got[:4] == want[:4]
            if got[2] or got[3]:
                break


def test_a_model_on_frozen_lake_predicts_from_the_integer_state(scratch):
    model = drl.PPO(gym.make("FrozenLake-v1", is_slippery=False), seed=1)
    model.learn(20_000)
    action, _ = model.predict(0)
    assert action.shape == () and 0 <= int(action) < 4
    assert model.predict(np.array([0, 1, 2]))[0].shape == (3,)
    mean, _ = drl.evaluate_policy(model, gym.make("FrozenLake-v1", is_slippery=False),
                                  n_eval_episodes=5)
    assert mean == 1.0
