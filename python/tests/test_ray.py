"""The Ray Tune example: a sweep of two short trials on this machine
finishes and reports both, each the run drl.train makes."""

import importlib.util
import pathlib

import pytest

ray = pytest.importorskip("ray", reason="ray[tune] is in python/requirements-test.txt")

EXAMPLE = pathlib.Path(__file__).parents[1] / "examples" / "ray_tune_sweep.py"


def load_example():
    spec = importlib.util.spec_from_file_location("ray_tune_sweep", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_two_trial_sweep_reports_both(scratch):
    sweep = load_example().sweep
    try:
        rows = sweep("q-learning", "GridWorld-5x5", 2000, [1, 2], {"gamma": [0.9]}, scratch / "out",
                     episodes=3)
    finally:
        ray.shutdown()
    assert [r["seed"] for r in rows] == [1, 2]
    for r in rows:
        run = pathlib.Path(r["run_dir"])
        assert (run / "checkpoint.safetensors").exists() and (run / "metrics.csv").exists()
        assert r["gamma"] == 0.9 and r["mean_return"] > 0, r
