"""The docs/python.md tutorial runs, and what it shows holds: the shipped model keeps the measured channels
and fills the others with energy, and the figure is written."""
import os

import numpy as np
import pytest

import tutorial

ROOT = tutorial.ROOT


def test_tutorial_runs(tmp_path):
    real = os.environ.get("R2S2_REAL_DATA", os.path.join(ROOT, "..", "shared", "realdata"))
    if not os.path.isdir(os.path.join(real, "awr1843-road", "radar")):
        pytest.skip("the shared road recording is absent (set R2S2_REAL_DATA or put it at ../shared/realdata)")
    out = tutorial.main(str(tmp_path))
    assert out["adc"].shape == (12, 32, 512)  # usrr: 3 Tx x 4 Rx virtual channels, 32 loops, 512 samples
    known = np.array(out["known"])
    assert np.array_equal(out["completed"][known], out["ula"][known])  # measured channels come back unchanged
    filled = np.sum(np.abs(out["completed"][~known]) ** 2)
    assert filled > 0.01 * np.sum(np.abs(out["ula"][~known]) ** 2)  # the model predicts, it does not zero-fill
    assert np.isfinite(out["bev"]).any()
    assert os.path.getsize(out["figure"]) > 10000
