"""Python side of bench/train: the same model (r2s2_model.build_model: --arch unet|local, --equivariant,
--channels-last, --bf16) and the same training step (loss of train/src/loss.h, Adam) in PyTorch, timed like
bench_train.cpp. Prints one JSON line."""
import argparse
import json
import statistics
import sys
import time

import torch

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from r2s2_model import build_model, r2s2_loss  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--channels", type=int, default=16)
    ap.add_argument("--inputs", type=int, default=4)
    ap.add_argument("--range-bins", type=int, default=128)
    ap.add_argument("--doppler-bins", type=int, default=48)
    ap.add_argument("--batch-frames", type=int, default=5)
    ap.add_argument("--arch", default="unet")
    ap.add_argument("--equivariant", type=int, default=0)
    ap.add_argument("--channels-last", type=int, default=0)
    ap.add_argument("--bf16", type=int, default=0)
    ap.add_argument("--local-width", type=int, default=0, help="local arch: hidden features (0 = the default)")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.set_num_interop_threads(a.threads)
    torch.manual_seed(1)
    n, k = a.channels, a.inputs
    first = (n - k) // 2
    positions = list(range(first, first + k))
    extra = {"local_width": a.local_width} if a.arch == "local" and a.local_width > 0 else {}
    net = build_model(n, positions, arch=a.arch, equivariant=bool(a.equivariant),
                      channels_last=bool(a.channels_last), bf16=bool(a.bf16), **extra)
    params = sum(p.numel() for p in net.parameters())
    known = torch.zeros(a.batch, n)
    known[:, positions] = 1
    in_array = torch.ones(n)
    data = torch.randn(a.batch, n, 2, a.range_bins, a.doppler_bins)
    opt = torch.optim.Adam(net.parameters(), lr=3.141e-4, betas=(0.9, 0.999))
    idx = torch.tensor(positions)

    def step():
        opt.zero_grad()
        x = data.index_select(1, idx)
        loss = r2s2_loss(net(x), data, known, in_array)
        loss.backward()
        opt.step()

    step()  # warm-up
    times = []
    for _ in range(a.steps):
        t = time.perf_counter()
        step()
        times.append(time.perf_counter() - t)
    net.eval()
    frame = data[:1].index_select(1, idx)
    everything = data.index_select(1, idx)
    lat, per_frame = [], []
    with torch.inference_mode():
        net(frame)
        for _ in range(a.frames):
            t = time.perf_counter()
            net(frame)
            lat.append(time.perf_counter() - t)
        for _ in range(a.batch_frames):
            t = time.perf_counter()
            net(everything)
            per_frame.append((time.perf_counter() - t) / a.batch)
    batched = statistics.median(per_frame)
    print(json.dumps({"impl": "pytorch-python", "torch": torch.__version__, "arch": a.arch,
                      "equivariant": bool(a.equivariant), "channels_last": bool(a.channels_last), "bf16": net.bf16,
                      "threads": a.threads, "parameters": params, "batch": a.batch, "step_s": statistics.median(times),
                      "inference_ms": 1e3 * statistics.median(lat), "inference_min_ms": 1e3 * min(lat),
                      "batched_ms_per_frame": 1e3 * batched,
                      "cells_per_s": a.range_bins * a.doppler_bins / batched}))


if __name__ == "__main__":
    main()
