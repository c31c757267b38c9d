"""Datasets: a round trip through r2s2.Dataset, and equality with the CLI's processing of the same frame."""
import os
import subprocess

import numpy as np
import pytest

import r2s2
from conftest import point_target


def test_round_trip(dataset, radar):
    ds = r2s2.Dataset(dataset)
    assert len(ds) == 3
    assert ds.radar.to_json() == radar.to_json()
    assert ds.indices("train") == [0, 1] and ds.indices("val") == [2]
    assert ds.provenance == {"kind": "python"}
    frames = list(ds)
    assert [f["index"] for f in frames] == [0, 1, 2]
    assert frames[1]["group"] == "g0" and frames[1]["time_s"] == pytest.approx(0.1)
    want = r2s2.point_target_cube(radar, [point_target(radar, 30, 1, 10.0)], noise_power=1e-6, seed=2)
    assert np.array_equal(frames[1]["adc"], want)  # stored bit for bit
    assert ds[-1]["index"] == 2
    with pytest.raises(IndexError):
        ds[3]


def test_missing_dataset_names_the_path(tmp_path):
    with pytest.raises(r2s2.Error, match=str(tmp_path)):
        r2s2.Dataset(str(tmp_path / "nothing"))


def test_range_doppler_equals_the_cli(dataset, radar, tool, tmp_path):
    frame = os.path.join(dataset, "frames", "000001.adc.npy")
    radar_path = str(tmp_path / "radar.json")
    radar.save(radar_path)
    out = str(tmp_path / "proc")
    subprocess.run([tool, "process", "--radar", radar_path, "--in", frame, "--out", out, "--threads", "2"],
                   check=True, capture_output=True)
    cli = np.load(os.path.join(out, "rd.npy"))
    ours = r2s2.range_doppler(np.load(frame), radar, threads=2)
    assert cli.shape == ours.shape
    assert np.array_equal(cli, ours)  # one code path: identical bits


def test_scene_and_simulation_equal_the_cli(radar, tool, tmp_path):
    glb = str(tmp_path / "u.glb")
    params = r2s2.generate_scene("urban", 5, glb, duration_s=2.0)
    assert "traffic" in params or "seed" in params
    cli_glb = str(tmp_path / "cli.glb")
    subprocess.run([tool, "scene", "--kind", "urban", "--seed", "5", "--duration", "2", "--out", cli_glb],
                   check=True, capture_output=True)
    assert open(glb, "rb").read() == open(cli_glb, "rb").read()
    opts = '{"trace": {"ray_spacing_deg": 2.0, "max_bounces": 1}}'
    out = str(tmp_path / "sim")
    s = r2s2.simulate(glb, radar, out, frames=2, seed=3, options_json=opts, threads=2)
    assert s["frames_written"] == 2
    ds = r2s2.Dataset(out)
    assert len(ds) == 2 and ds[0]["labels"] is not None
    opts_path = tmp_path / "opts.json"
    opts_path.write_text(opts)
    radar_path = str(tmp_path / "radar.json")
    radar.save(radar_path)
    cli_out = str(tmp_path / "cli_sim")
    subprocess.run([tool, "sim", "--scene", glb, "--radar", radar_path, "--out", cli_out, "--frames", "2", "--seed", "3",
                    "--options", str(opts_path), "--threads", "2", "--quiet"], check=True, capture_output=True)
    for i in range(2):
        name = "frames/%06d.adc.npy" % i
        assert open(os.path.join(out, name), "rb").read() == open(os.path.join(cli_out, name), "rb").read()
