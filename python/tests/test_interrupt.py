"""Ctrl-C (SIGINT) stops every learn in a process at its next step, with a
final checkpoint, and raises KeyboardInterrupt; Python's own handler stays
in place, so Ctrl-C outside learn is Python's as always."""

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import os, signal, threading, time
    import drl

    def interrupt_soon(model, after_steps):
        # SIGINT to this process once the run is under way.
        def watch():
            while model.num_timesteps < after_steps:
                time.sleep(0.005)
            os.kill(os.getpid(), signal.SIGINT)
        threading.Thread(target=watch, daemon=True).start()

    model = drl.PPO("CartPole-v1", seed=1)
    for attempt in (1, 2):
        interrupt_soon(model, model.num_timesteps + 1000)
        try:
            model.learn(10_000_000, reset_num_timesteps=False)
        except KeyboardInterrupt:
            at = model.num_timesteps
            assert 1000 <= at < 1_000_000, at
            assert (model.run_dir / "checkpoint.safetensors").exists()
            print(f"interrupted {attempt} at {at}", flush=True)
        else:
            raise SystemExit("learn was not interrupted")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    # The model is at its last checkpoint and goes on from it.
    before = model.num_timesteps
    model.learn(256, reset_num_timesteps=False)
    assert model.num_timesteps == before + 256
    # drl.train stops the same way.
    stop = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    stop.start()
    try:
        drl.train("ppo", env="CartPole-v1", steps=10_000_000, out="train-run")
    except KeyboardInterrupt:
        print("train interrupted", flush=True)
    # And Ctrl-C outside learn is Python's KeyboardInterrupt, as ever.
    threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT)).start()
    try:
        time.sleep(5)
    except KeyboardInterrupt:
        print("sleep interrupted", flush=True)
""")


def test_two_learns_interrupted_by_sigint_both_raise_keyboard_interrupt(scratch):
    done = subprocess.run([sys.executable, "-c", SCRIPT], cwd=scratch, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    assert [line.split(" at ")[0] for line in lines[:2]] == ["interrupted 1", "interrupted 2"]
    assert lines[2:] == ["train interrupted", "sleep interrupted"]
    assert (scratch / "train-run" / "checkpoint.safetensors").exists()
