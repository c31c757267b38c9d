"""docs/python.md's tutorial, run as a test (tests/python/test_tutorial.py): the shared AWR1843 road recording,
one frame through the core chain, its bird's-eye view, then the same frame with the array completed by the
shipped awr1843-usrr super-resolution model.

Usage: python3 tests/python/tutorial.py OUT_DIR   (R2S2_REAL_DATA: the shared recordings, default ../shared/realdata)
"""
import os
import sys

import matplotlib
matplotlib.use("Agg")  # files, no display
import matplotlib.pyplot as plt
import numpy as np

import r2s2

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    real = os.environ.get("R2S2_REAL_DATA", os.path.join(ROOT, "..", "shared", "realdata"))
    capture = r2s2.CaptureDescription.load(os.path.join(ROOT, "configs", "captures", "awr1843-road.json"))

    # 1. One frame of the usrr sub-frame (3 Tx x 4 Rx TDM), decoded from the DCA1000 files.
    radar = capture.radar("usrr")
    adc = r2s2.read_capture_frame(capture, 40, "usrr", os.path.join(real, "awr1843-road", "radar"))
    print("frame 40:", adc.shape, adc.dtype, "radar", radar.name)

    # 2. Range-Doppler (TDM-compensated), range-azimuth and the bird's-eye view over the measured array.
    rd = r2s2.range_doppler(adc, radar)
    ra, azimuth = r2s2.range_azimuth_map(rd, radar, "fft", 128)
    bev, extent = r2s2.birds_eye(ra, radar, azimuth)

    # 3. The shipped model completes the central ULA channels to the full array; beamform both.
    model = r2s2.Model(os.path.join(ROOT, "models", "awr1843-usrr-superres.pt"))
    model.check_radar(radar)
    ula = model.ula_range_doppler(adc, radar)
    known = model.default_known()
    measured = np.where(np.array(known)[:, None, None], ula, 0).astype(np.complex64)
    completed = model.reconstruct(ula)

    def ula_bev(cube):
        power = np.abs(np.fft.fftshift(np.fft.fft(cube, 64, axis=0), axes=0)) ** 2  # (azimuth bin, range, Doppler)
        ra_ula = power.sum(axis=2).T.astype(np.float32)                           # (range, azimuth bin)
        _, spacing = radar.azimuth_ula()
        sines = (np.arange(64) - 32) * radar.wavelength_m / (64 * spacing)
        az = np.where(np.abs(sines) <= 1, np.arcsin(np.clip(sines, -1, 1)), np.nan)
        return r2s2.birds_eye(ra_ula, radar, list(az))

    views = [("all virtual channels (FFT)", bev, extent), ("measured %d of %d ULA channels" % (sum(known), len(known)), *ula_bev(measured)),
             ("completed by the shipped model", *ula_bev(completed))]
    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    for ax, (title, image, ext) in zip(axes, views):
        db = 10 * np.log10(np.maximum(image, 1e-12))
        top = np.nanpercentile(db, 99.5)  # the leakage at the radar would otherwise set the scale
        ax.imshow(db, extent=ext, vmin=top - 30, vmax=top, cmap="viridis")
        ax.set_title(title)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    fig.tight_layout()
    path = os.path.join(out_dir, "tutorial_bev.png")
    fig.savefig(path, dpi=80)
    print("wrote", path)
    return {"adc": adc, "rd": rd, "bev": bev, "ula": ula, "completed": completed, "known": known, "figure": path}


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "out/tutorial")
