"""The per-frame core chain called from Python (r2s2 bindings) on bench/core's cube: range-Doppler, FFT
range-azimuth map (64 bins), range-Doppler power and CA-CFAR with one look per virtual channel, the stages of
bench_core's chain. Prints JSON with frames/s.

Usage: bench_chain.py --radar RADAR.json --cube CUBE.npy --threads T --seconds S
"""
import argparse
import json
import time

import numpy as np

import r2s2


def rate(fn, seconds):
    fn()  # warm-up: plans and caches
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        dt = time.perf_counter() - t0
        if dt >= seconds and n >= 5:
            return n / dt


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--radar", required=True)
    p.add_argument("--cube", required=True)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--seconds", type=float, default=3.0)
    a = p.parse_args()
    radar = r2s2.RadarConfig.load(a.radar)
    cube = np.load(a.cube)
    looks = radar.num_virtual_channels

    processor = r2s2.RangeDopplerProcessor(radar, threads=a.threads)  # set up once, as the C++ chain does
    # One output cube reused from frame to frame, as the C++ streaming loop reuses its cube.
    rd = np.empty((looks, radar.range_bins, radar.doppler_bins), dtype=np.complex64)

    # The C++ chain holds its cube as complex64 (zero imaginary parts for a real-sampling radar), so the
    # like-for-like figure starts from the same array; a float32 file's cube needs one widening copy more,
    # timed separately.
    cube_complex = cube.astype(np.complex64)

    def chain(adc):
        processor.process(adc, out=rd)
        r2s2.range_azimuth_map(rd, radar, "fft", 64, threads=a.threads)
        r2s2.cfar(r2s2.range_doppler_power(rd, threads=a.threads), "ca", looks=looks, threads=a.threads)

    print(json.dumps({"radar": radar.name, "python_fps": rate(lambda: chain(cube_complex), a.seconds),
                      "python_fps_file_dtype": rate(lambda: chain(cube), a.seconds), "cube_dtype": str(cube.dtype)}))


if __name__ == "__main__":
    main()
