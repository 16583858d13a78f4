"""Latency of PyTorch CPU eager (float32) on the network steps drl's
`cargo bench --bench nn` times (docs/benchmarks.md, "Networks and
optimizers"): microseconds per call, the median over --repeats timed runs of
a fixed number of calls each, after untimed warm-up calls.

Cases (`--only`, comma-separated; all by default). A training step is
zero_grad(set_to_none) + forward + loss + backward + Adam (lr 1e-3) on fixed
random inputs and targets:

  i    MLP 4-64-64-2 tanh, batch 1, forward only: (i) under no_grad,
       (i b) from a numpy observation to an int action (as_tensor,
       argmax, item), (i c) under inference_mode; 5 x --iters calls
  ii   the same MLP, batch 64, MSE training step; --iters calls
  iii  MLP 8-256-256-4 relu, batch 256, MSE training step; --iters calls
  iv   Double-DQN update: online and target 4-128-64-2 relu, batch 64,
       gamma 0.99, target = r + gamma (1 - done) Q_target(s', argmax Q(s')),
       Huber (smooth L1, beta 1) loss; (iv b) the same with MSE; --iters
  v    MinAtar CNN, batch 32 x 4x10x10: conv 16 3x3 stride 1, relu,
       fc 1024-128, relu, 128-6, MSE training step (max(--iters/2, 200)
       calls); (v b) batch 1 forward under no_grad (--iters calls)
  vi   Nature-DQN CNN, batch 32 x 4x84x84: conv 32 8x8/4, 64 4x4/2,
       64 3x3/1, relu each, fc 3136-512, relu, 512-6, MSE training step
       (30 calls); (vi b) batch 1 forward under no_grad (200 calls)

--threads sets torch's intra-op threads and, before torch is imported,
OMP_NUM_THREADS and MKL_NUM_THREADS (unless already set: set them to the
same N yourself for a clean comparison). Take the better of 1 and 2 threads:

    OMP_NUM_THREADS=1 python python/benches/peer_torch.py --iters 1000 --repeats 7 --threads 1
    OMP_NUM_THREADS=2 python python/benches/peer_torch.py --iters 1000 --repeats 7 --threads 2
    python python/benches/peer_torch.py --only v,vi --json

The first line states torch's version, threads and BLAS. Needs torch
(`pip install torch`; the registry's build is CUDA's, and runs on CPU) and
numpy.
"""

import argparse
import json
import os
import re
import statistics
import sys
import time

CASES = ["i", "ii", "iii", "iv", "v", "vi"]


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--iters", type=int, default=1000, help="calls per timed run (each case scales it, see above; default 1000)")
    p.add_argument("--repeats", type=int, default=5, help="timed runs per case; the median is reported (default 5)")
    p.add_argument("--only", default="", help=f"comma-separated cases out of {','.join(CASES)} (default: all)")
    p.add_argument("--threads", type=int, default=2, help="torch intra-op threads (default 2)")
    p.add_argument("--json", action="store_true", help="one JSON object per line instead of labelled lines")
    args = p.parse_args(argv)
    args.cases = [c for c in args.only.split(",") if c] if args.only else list(CASES)
    unknown = sorted(set(args.cases) - set(CASES))
    if unknown:
        p.error(f"unknown case(s) {','.join(unknown)}; choose from {','.join(CASES)}")
    if args.iters < 1 or args.repeats < 1 or args.threads < 1:
        p.error("--iters, --repeats and --threads must be positive")
    return args


ARGS = parse_args(sys.argv[1:]) if __name__ == "__main__" else None
if ARGS is not None:
    # OpenMP reads these when torch loads, so they are set before the import.
    os.environ.setdefault("OMP_NUM_THREADS", str(ARGS.threads))
    os.environ.setdefault("MKL_NUM_THREADS", str(ARGS.threads))

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F


def mlp(widths, activation):
    """Linear layers between consecutive widths, `activation` between them."""
    layers = []
    for k, (n_in, n_out) in enumerate(zip(widths, widths[1:])):
        if k:
            layers.append(activation())
        layers.append(nn.Linear(n_in, n_out))
    return nn.Sequential(*layers)


def minatar_cnn(channels=4, actions=6):
    return nn.Sequential(
        nn.Conv2d(channels, 16, 3, stride=1), nn.ReLU(), nn.Flatten(),
        nn.Linear(16 * 8 * 8, 128), nn.ReLU(), nn.Linear(128, actions),
    )


def nature_cnn(channels=4, actions=6):
    return nn.Sequential(
        nn.Conv2d(channels, 32, 8, stride=4), nn.ReLU(),
        nn.Conv2d(32, 64, 4, stride=2), nn.ReLU(),
        nn.Conv2d(64, 64, 3, stride=1), nn.ReLU(), nn.Flatten(),
        nn.Linear(64 * 7 * 7, 512), nn.ReLU(), nn.Linear(512, actions),
    )


def training_step(net, inputs, targets):
    """One MSE + Adam step of `net` on a fixed batch, as a closure."""
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)

    def step():
        optimizer.zero_grad(set_to_none=True)
        F.mse_loss(net(inputs), targets).backward()
        optimizer.step()

    return step


def forward_no_grad(net, inputs):
    def forward():
        with torch.no_grad():
            net(inputs)

    return forward


def double_dqn_update(batch=64, gamma=0.99, huber=True):
    online = mlp([4, 128, 64, 2], nn.ReLU)
    target = mlp([4, 128, 64, 2], nn.ReLU)
    target.load_state_dict(online.state_dict())
    optimizer = torch.optim.Adam(online.parameters(), lr=1e-3)
    obs, next_obs = torch.randn(batch, 4), torch.randn(batch, 4)
    actions = torch.randint(0, 2, (batch, 1))
    rewards = torch.randn(batch)
    not_done = 1.0 - (torch.rand(batch) < 0.05).float()
    loss_fn = F.smooth_l1_loss if huber else F.mse_loss

    def update():
        with torch.no_grad():
            best = online(next_obs).argmax(dim=1, keepdim=True)
            bootstrap = target(next_obs).gather(1, best).squeeze(1)
            td_target = rewards + gamma * not_done * bootstrap
        predicted = online(obs).gather(1, actions).squeeze(1)
        loss = loss_fn(predicted, td_target)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()

    return update


class Report:
    def __init__(self, as_json, repeats):
        self.as_json, self.repeats = as_json, repeats

    def header(self, info):
        if self.as_json:
            print(json.dumps({"meta": info}), flush=True)
        else:
            print("# " + ", ".join(f"{k} {v}" for k, v in info.items()), flush=True)

    def time(self, case, label, fn, calls, warm_up):
        for _ in range(warm_up):
            fn()
        per_call_us = []
        for _ in range(self.repeats):
            start = time.perf_counter()
            for _ in range(calls):
                fn()
            per_call_us.append((time.perf_counter() - start) / calls * 1e6)
        record = {
            "case": case,
            "what": label,
            "unit": "us/call",
            "median": round(statistics.median(per_call_us), 2),
            "min": round(min(per_call_us), 2),
            "max": round(max(per_call_us), 2),
            "calls_per_repeat": calls,
            "repeats": self.repeats,
            "threads": torch.get_num_threads(),
        }
        if self.as_json:
            print(json.dumps(record), flush=True)
        else:
            print(
                f"{'(' + case + ')':<7} {label:<58} median {record['median']:>10.2f} us  "
                f"(min {record['min']:.2f}, max {record['max']:.2f}; "
                f"{self.repeats} x {calls} calls, {record['threads']} thread(s))",
                flush=True,
            )


def torch_info():
    blas = re.search(r"BLAS_INFO=(\w+)", torch.__config__.show())
    return {
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "interop_threads": torch.get_num_interop_threads(),
        "mkldnn": torch.backends.mkldnn.is_available(),
        "blas": blas.group(1) if blas else None,
        "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
    }


def main(args):
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    n = args.iters
    report = Report(args.json, args.repeats)
    report.header(torch_info())

    if "i" in args.cases:
        net = mlp([4, 64, 64, 2], nn.Tanh)
        x = torch.randn(1, 4)
        observation = np.random.default_rng(0).standard_normal(4).astype(np.float32)

        def act():
            with torch.no_grad():
                int(net(torch.as_tensor(observation).unsqueeze(0)).argmax(dim=1).item())

        def forward_inference():
            with torch.inference_mode():
                net(x)

        report.time("i", "MLP 4-64-64-2 tanh, batch 1, forward, no_grad", forward_no_grad(net, x), 5 * n, 500)
        report.time("i b", "the same, numpy obs -> argmax -> int action", act, 5 * n, 500)
        report.time("i c", "the same forward, inference_mode", forward_inference, 5 * n, 500)
    if "ii" in args.cases:
        net = mlp([4, 64, 64, 2], nn.Tanh)
        step = training_step(net, torch.randn(64, 4), torch.randn(64, 2))
        report.time("ii", "MLP 4-64-64-2 tanh, batch 64, MSE + Adam step", step, n, 200)
    if "iii" in args.cases:
        net = mlp([8, 256, 256, 4], nn.ReLU)
        step = training_step(net, torch.randn(256, 8), torch.randn(256, 4))
        report.time("iii", "MLP 8-256-256-4 relu, batch 256, MSE + Adam step", step, n, 200)
    if "iv" in args.cases:
        report.time("iv", "Double-DQN 4-128-64-2 relu, batch 64, Huber + Adam", double_dqn_update(huber=True), n, 200)
        report.time("iv b", "Double-DQN 4-128-64-2 relu, batch 64, MSE + Adam", double_dqn_update(huber=False), n, 200)
    if "v" in args.cases:
        net = minatar_cnn()
        step = training_step(net, torch.randn(32, 4, 10, 10), torch.randn(32, 6))
        report.time("v", "MinAtar CNN, batch 32 x 4x10x10, MSE + Adam step", step, max(n // 2, 200), 50)
        report.time("v b", "MinAtar CNN, batch 1, forward, no_grad", forward_no_grad(net, torch.randn(1, 4, 10, 10)), n, 100)
    if "vi" in args.cases:
        net = nature_cnn()
        step = training_step(net, torch.randn(32, 4, 84, 84), torch.randn(32, 6))
        report.time("vi", "Nature CNN, batch 32 x 4x84x84, MSE + Adam step", step, 30, 5)
        report.time("vi b", "Nature CNN, batch 1, forward, no_grad", forward_no_grad(net, torch.randn(1, 4, 84, 84)), 200, 20)


if __name__ == "__main__":
    main(ARGS)
