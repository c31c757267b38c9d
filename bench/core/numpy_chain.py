#!/usr/bin/env python3
"""NumPy baseline of r2s2's per-frame chain: range FFT, Doppler FFT (shifted), TDM compensation, FFT beamforming
over the azimuth ULA, range-azimuth map and 2-D CA-CFAR. Run by bench/core/run.sh beside the C++ chain; it
times itself, and checks its range-Doppler cube against the one the C++ chain wrote."""
import argparse
import json
import sys
import time

import numpy as np


def hann(n):
    w = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)  # periodic, as core/src/window.cpp
    return (w / w.mean()).astype(np.float32)


def chain(cube, meta):
    c, m, s = cube.shape
    w = hann(s)[None, None, :] * hann(m)[None, :, None]
    if meta["real"]:
        spec = np.fft.rfft(cube.real * w, axis=2)[:, :, : s // 2]
    else:
        spec = np.fft.fft(cube * w, axis=2)
    rd = np.fft.fftshift(np.fft.fft(spec, axis=1), axes=1).transpose(0, 2, 1)
    # TDM: channel of Tx slot k picks up 2 pi f_D k T_chirp.
    d = rd.shape[2]
    fd = (np.arange(d) - d // 2) / (d * meta["loop_period_s"])
    slots = np.array(meta["tdm_slots"])[:, None]
    rd = rd * np.exp(-2j * np.pi * fd[None, :] * slots * meta["chirp_period_s"])[:, None, :]
    ula = rd[meta["ula"]] * hann(len(meta["ula"]))[:, None, None]
    beams = np.fft.fftshift(np.fft.fft(ula, n=meta["azimuth_bins"], axis=0), axes=0)[::-1]
    range_azimuth = (np.abs(beams) ** 2).sum(axis=2).T
    power = (np.abs(rd) ** 2).sum(axis=0)
    g, t = meta["guard"], meta["train"]
    # CA-CFAR: window sums by 2-D cumulative sums (range clipped, Doppler circular).
    outer = box_sum(power, g[0] + t[0], g[1] + t[1])
    inner = box_sum(power, g[0], g[1])
    n_train = (2 * (g[0] + t[0]) + 1) * (2 * (g[1] + t[1]) + 1) - (2 * g[0] + 1) * (2 * g[1] + 1)
    detections = power > meta["alpha"] * (outer - inner) / n_train
    return rd.astype(np.complex64), range_azimuth, detections


def box_sum(x, hr, hd):
    padded = np.concatenate([x[:, -hd:], x, x[:, :hd]], axis=1)
    padded = np.pad(padded, ((hr, hr), (0, 0)))
    c = np.cumsum(np.cumsum(padded, axis=0), axis=1)
    c = np.pad(c, ((1, 0), (1, 0)))
    r, d = x.shape
    kr, kd = 2 * hr + 1, 2 * hd + 1
    return c[kr:kr + r, kd:kd + d] - c[:r, kd:kd + d] - c[kr:kr + r, :d] + c[:r, :d]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--meta", required=True)
    ap.add_argument("--cube", required=True)
    ap.add_argument("--rd", required=True, help="range-Doppler cube written by the C++ chain")
    ap.add_argument("--seconds", type=float, default=3.0)
    a = ap.parse_args()
    meta = json.load(open(a.meta))
    cube = np.load(a.cube)
    if cube.dtype != np.complex64:
        cube = cube.astype(np.float32)
    rd, _, _ = chain(cube, meta)
    frames, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < a.seconds:
        chain(cube, meta)
        frames += 1
    fps = frames / (time.perf_counter() - t0)
    ref = np.load(a.rd)
    rel = float(np.linalg.norm(rd - ref) / np.linalg.norm(ref))
    print(json.dumps({"numpy_fps": fps, "rd_relative_error": rel}))
    return 0 if rel < 1e-4 else 1


if __name__ == "__main__":
    sys.exit(main())
