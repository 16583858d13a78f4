"""drl.make_vec: the batch of gymnasium's SyncVectorEnv over gymnasium.make,
step for step, in each autoreset mode; arrays filled in place."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import drl


def reference(env_id, n, mode):
    return SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n)], autoreset_mode=mode)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1", "MountainCar-v0"])
def test_autoreset_matches_gymnasiums_vector_env(env_id, mode):
    n = 4
    ours, theirs = drl.make_vec(env_id, n, autoreset_mode=mode), reference(env_id, n, mode)
    assert ours.single_observation_space == theirs.single_observation_space
    assert ours.action_space == theirs.action_space
    a, _ = ours.reset(seed=5)
    b, _ = theirs.reset(seed=5)
    np.testing.assert_array_equal(a, b)
    theirs.action_space.seed(5)
    finished = 0
    for t in range(600):
        actions = theirs.action_space.sample()
        oa, ra, ta, ua, ia = ours.step(actions)
        ob, rb, tb, ub, ib = theirs.step(actions)
        np.testing.assert_allclose(oa, ob, rtol=0, atol=1e-6, err_msg=f"step {t}")
        np.testing.assert_allclose(ra, rb, rtol=1e-6, atol=1e-6)
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_array_equal(ua, ub)
        if mode == AutoresetMode.SAME_STEP and "_final_obs" in ib:
            np.testing.assert_array_equal(ia["_final_obs"], ib["_final_obs"])
            for i in np.flatnonzero(ib["_final_obs"]):
                np.testing.assert_allclose(ia["final_obs"][i], ib["final_obs"][i], atol=1e-6)
        finished += int(np.sum(ta | ua))
    assert finished > 0, "no episode ended: autoreset was not exercised"


def test_disabled_autoreset_resets_only_the_masked_envs():
    envs = drl.make_vec("CartPole-v1", 3, autoreset_mode=AutoresetMode.DISABLED)
    first, _ = envs.reset(seed=0)
    for _ in range(5):
        envs.step(np.array([1, 1, 1]))
    moved, _, _, _, _ = envs.step(np.array([1, 1, 1]))
    again, _ = envs.reset(seed=0, options={"reset_mask": np.array([True, False, True])})
    np.testing.assert_array_equal(again[0], first[0])
    np.testing.assert_array_equal(again[1], moved[1])


def test_without_copies_the_arrays_are_filled_in_place():
    envs = drl.make_vec("CartPole-v1", 8, copy=False)
    obs, _ = envs.reset(seed=0)
    nxt, rewards, _, _, _ = envs.step(np.zeros(8, dtype=np.int64))
    assert nxt is obs, "the same array, refilled"
    assert rewards.dtype == np.float64 and nxt.dtype == np.float32
    copied = drl.make_vec("CartPole-v1", 8)
    o1, _ = copied.reset(seed=0)
    o2, *_ = copied.step(np.zeros(8, dtype=np.int64))
    assert o1 is not o2 and not np.array_equal(o1, o2)


def test_seeds_per_env_and_bad_actions():
    envs = drl.make_vec("CartPole-v1", 2)
    a, _ = envs.reset(seed=[3, 9])
    single = drl.make("CartPole-v1")
    np.testing.assert_array_equal(a[1], single.reset(seed=9)[0])
    with pytest.raises(ValueError):
        envs.step(np.array([0, -1]))
    with pytest.raises(ValueError):
        envs.step(np.array([0, 7]))
    # Env i takes seed + i: a seed whose last env's seed would wrap is refused.
    with pytest.raises(ValueError, match="beyond"):
        envs.reset(seed=2**64 - 1)


def test_runs_in_one_process_each_size_their_own_compute_pool(tmp_path):
    for threads in (1, 2):
        run = drl.train("ppo", env="CartPole-v1", steps=256, seed=1,
                        out=str(tmp_path / f"threads-{threads}"), threads=threads)
        assert (run / "checkpoint.safetensors").exists()


def test_sb3s_ppo_on_drls_vec_env_logs_episode_returns_without_a_monitor():
    sb3 = pytest.importorskip("stable_baselines3", reason="stable-baselines3 is not installed")
    import drl.sb3

    env = drl.sb3.VecEnv("CartPole-v1", 4)
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=1)
    model.learn(512)
    assert len(model.ep_info_buffer) > 0
    episode = model.ep_info_buffer[0]
    assert episode["l"] >= 1 and episode["r"] == float(episode["l"])


def test_a_vector_env_draws_each_env_with_rgb_array():
    envs = drl.make_vec("CartPole-v1", 3, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 3
    assert all(f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3 for f in frames)
    one = drl.make("CartPole-v1", render_mode="rgb_array")
    one.reset(seed=0)
    assert np.array_equal(frames[0], one.render())
    assert not np.array_equal(frames[0], frames[1])    # env 1 is seeded 0 + 1
    assert drl.make_vec("CartPole-v1", 2).render() is None
    with pytest.raises(ValueError, match="render_mode"):
        drl.make_vec("CartPole-v1", 2, render_mode="human")


def test_sb3s_vec_env_renders_and_runs_the_env_methods_drl_envs_have():
    pytest.importorskip("stable_baselines3", reason="stable-baselines3 is not installed")
    import drl.sb3

    env = drl.sb3.VecEnv("CartPole-v1", 2, render_mode="rgb_array")
    env.reset()
    assert env.render_mode == "rgb_array"
    images = env.get_images()
    assert len(images) == 2 and images[0].shape[2] == 3
    assert [f.shape for f in env.env_method("render", indices=[1])] == [images[1].shape]
    assert env.render().ndim == 3                      # SB3 tiles the images
    assert env.get_attr("env_id") == ["CartPole-v1", "CartPole-v1"]
    with pytest.raises(AttributeError, match="render"):
        env.env_method("seed_everything")
