"""Shared fixtures: the radar presets and a small analytic dataset written through the bindings."""
import os

import numpy as np
import pytest

import r2s2


@pytest.fixture(scope="session")
def radar():
    return r2s2.RadarConfig.preset("paper-16ch")


@pytest.fixture(scope="session")
def tool():
    """The r2s2 CLI of the same build (R2S2_TOOL), for equality checks against the bindings."""
    path = os.environ.get("R2S2_TOOL", "")
    if not path or not os.path.exists(path):
        pytest.skip("R2S2_TOOL is not set to the built r2s2 program")
    return path


def point_target(radar, range_bin=40, doppler_offset=5, azimuth_deg=20.0, amplitude=1.0):
    """A target on exact range and Doppler bins (so every closed form holds to float precision)."""
    return {
        "range_m": range_bin * radar.range_resolution_m,
        "velocity_mps": doppler_offset * radar.velocity_resolution_mps,
        "azimuth_rad": np.deg2rad(azimuth_deg),
        "amplitude": amplitude,
    }


@pytest.fixture(scope="session")
def dataset(tmp_path_factory, radar):
    path = str(tmp_path_factory.mktemp("ds"))
    frames = []
    for i in range(3):
        adc = r2s2.point_target_cube(radar, [point_target(radar, 20 + 10 * i, i, 10.0 * i)], noise_power=1e-6, seed=i + 1)
        r2s2.write_dataset_frame(path, radar, i, adc)
        frames.append({"index": i, "split": "val" if i == 2 else "train", "group": "g%d" % (i // 2), "time_s": 0.1 * i})
    r2s2.save_dataset(path, radar, frames)
    return path
