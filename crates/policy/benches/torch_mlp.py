"""PyTorch CPU counterpart of benches/mlp.rs (not run in CI).

Same work as the Rust bench: an MLP 261-512-256-128-18 with ELU, minibatch 24576, MSE loss to a
fixed target, backward, clip_grad_norm_(1.0), Adam step; plus inference latency (no_grad) for 1
and 4096 observations. Prints samples/s and microseconds.

    pip install torch numpy   # PyPI's Linux wheel is the CUDA build; it runs on the CPU
    python crates/policy/benches/torch_mlp.py [--threads 2] [--iters 10]
"""

import argparse
import time

import torch
from torch import nn

OBS, ACT, BATCH = 261, 18, 24576


def mlp():
    return nn.Sequential(
        nn.Linear(OBS, 512),
        nn.ELU(),
        nn.Linear(512, 256),
        nn.ELU(),
        nn.Linear(256, 128),
        nn.ELU(),
        nn.Linear(128, ACT),
    )


def timeit(fn, iters, warmup=2):
    """Mean seconds per call (and the fastest call, robust to a busy machine)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(iters):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return sum(times) / iters, min(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--iters", type=int, default=10)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    net = mlp()
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    x = torch.rand(BATCH, OBS) * 2 - 1
    target = torch.rand(BATCH, ACT) * 2 - 1

    def step():
        opt.zero_grad(set_to_none=False)
        loss = ((net(x) - target) ** 2).mean()
        loss.backward()
        nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        opt.step()

    dt, best = timeit(step, a.iters)
    print(f"torch {torch.__version__} threads={torch.get_num_threads()}")
    print(
        f"train fwd+bwd+adam b{BATCH}: {dt * 1e3:.1f} ms/step (best {best * 1e3:.1f}), "
        f"{BATCH / dt:,.0f} samples/s"
    )
    with torch.no_grad():
        o1 = x[:1].clone()
        o4k = x[:4096].clone()
        d1, _ = timeit(lambda: net(o1), 2000, warmup=100)
        d4k, _ = timeit(lambda: net(o4k), 50, warmup=5)
    print(f"inference 1 obs: {d1 * 1e6:.1f} us; 4096 obs: {d4k * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
