"""The core chain from Python on closed-form cases, and its refusal of bad arrays."""
import json

import numpy as np
import pytest

import r2s2
from conftest import point_target


def test_version_and_radar_description(radar):
    assert r2s2.__version__.count(".") == 2
    assert radar.name == "paper-16ch"
    assert radar.num_virtual_channels == 16
    # Derived quantities are the closed forms of docs/conventions.md.
    c = 299792458.0
    bandwidth = 11718750000000.0 * 256 / 10e6
    assert radar.range_resolution_m == pytest.approx(c / (2 * bandwidth), rel=1e-12)
    assert radar.range_bins == 128  # real sampling keeps samples / 2 bins
    channels, spacing = radar.azimuth_ula()
    assert len(channels) == 16
    assert spacing == pytest.approx(radar.wavelength_m / 2, rel=1e-3)  # lambda/2 at 79 GHz
    again = r2s2.RadarConfig.from_json(radar.to_json(), "round trip")
    assert again.to_json() == radar.to_json()


def test_radar_errors_name_the_key(tmp_path):
    bad = json.loads(r2s2.RadarConfig.preset("paper-16ch").to_json())
    bad["waveform"]["samples_per_chirp"] = -4
    with pytest.raises(r2s2.Error, match="samples_per_chirp"):
        r2s2.RadarConfig.from_json(json.dumps(bad), "bad.json")
    with pytest.raises(r2s2.Error, match="not found"):
        r2s2.RadarConfig.preset("no-such-radar")
    with pytest.raises(r2s2.Error, match=str(tmp_path / "missing.json")):
        r2s2.RadarConfig.load(str(tmp_path / "missing.json"))


def test_point_target_lands_in_its_range_doppler_and_angle_bin(radar):
    adc = r2s2.point_target_cube(radar, [point_target(radar, 40, 5, 20.0)], threads=2)
    assert adc.dtype == np.complex64
    assert adc.shape == (16, radar.doppler_bins, radar.samples_per_chirp)
    rd = r2s2.range_doppler(adc, radar, threads=2)
    assert rd.shape == (16, radar.range_bins, radar.doppler_bins)
    power = r2s2.range_doppler_power(rd)
    r, d = np.unravel_index(np.argmax(power), power.shape)
    assert (r, d) == (40, radar.doppler_bins // 2 + 5)
    az = r2s2.estimate_azimuths(list(rd[:, r, d]), radar)
    # 16 elements, no noise: the interpolated FFT peak sits within a tenth of a degree.
    assert np.rad2deg(az[0]) == pytest.approx(20.0, abs=0.1)
    ra, axis = r2s2.range_azimuth_map(rd, radar, "fft", 256)
    assert ra.shape == (radar.range_bins, 256)
    col = int(np.nanargmax(ra[40]))
    assert np.rad2deg(axis[col]) == pytest.approx(20.0, abs=0.6)  # one 256-point bin is about 0.45 deg here


def test_parseval_of_the_range_fft(radar):
    """With rectangular windows the unnormalised FFT of a real tone carries samples/2 times its energy."""
    rng = np.random.default_rng(3)
    adc = np.zeros((16, radar.doppler_bins, radar.samples_per_chirp), np.complex64)
    adc.real = rng.standard_normal(adc.shape)
    rd = r2s2.range_doppler(adc, radar, range_window="rect", doppler_window="rect", compensate_tdm=False,
                            disambiguate_tdm=False)
    # Real input: the positive-frequency half holds half the energy (N/2 bins of N), times N x chirps.
    e_time = np.sum(np.abs(adc) ** 2)
    e_freq = np.sum(np.abs(rd) ** 2)
    n, chirps = radar.samples_per_chirp, radar.doppler_bins
    assert e_freq / (e_time * n * chirps) == pytest.approx(0.5, rel=0.02)  # DC and Nyquist bins aside


def test_cfar_finds_the_target_and_few_false_alarms(radar):
    adc = r2s2.point_target_cube(radar, [point_target(radar, 60, -3, 0.0, 0.05)], noise_power=1e-4, seed=5)
    power = r2s2.range_doppler_power(r2s2.range_doppler(adc, radar))
    res = r2s2.cfar(power, "ca", pfa=1e-4)
    assert res["detected"].shape == power.shape
    assert res["detected"][60, radar.doppler_bins // 2 - 3] == 1
    # pfa 1e-4 over 6144 cells: a handful of false alarms at most around the target's skirt.
    assert 1 <= res["count"] <= 12


def test_baselines_and_metrics(radar):
    adc = r2s2.point_target_cube(radar, [point_target(radar, 30, 2, -15.0)], noise_power=1e-6, seed=2)
    ula = r2s2.extract_ula(r2s2.range_doppler(adc, radar), radar)
    known = [6 <= c <= 9 for c in range(16)]
    zero = r2s2.reconstruct_channels(ula, known, "zero_fill")
    assert np.all(zero[[c for c in range(16) if not known[c]]] == 0)
    assert np.array_equal(zero[6:10], ula[6:10])
    evaluated = [c for c in range(16) if not known[c]]
    m_zero = r2s2.reconstruction_metrics(zero, ula, evaluated)
    assert m_zero["rd_l1"] == pytest.approx(1.0)  # nothing predicted: the whole label is missed
    wave = r2s2.reconstruct_channels(ula, known, "plane_wave", radar)
    m_wave = r2s2.reconstruction_metrics(wave, ula, evaluated)
    assert m_wave["signal_bf_l1"] < 0.2 < m_zero["signal_bf_l1"]  # one plane wave is extrapolated exactly
    assert set(r2s2.baseline_names) >= {"zero_fill", "linear", "cubic", "burg", "plane_wave"}


@pytest.mark.parametrize("bad, message", [
    (np.zeros((16, 48, 256), np.complex128), "complex64"),
    (np.zeros((16, 48), np.complex64), "3-D"),
    (np.zeros((8, 48, 256), np.complex64), r"\(16, 48, 256\)"),
    ([1, 2, 3], "NumPy array"),
])
def test_bad_arrays_raise_value_error_naming_the_argument(radar, bad, message):
    with pytest.raises(ValueError, match="adc") as e:
        r2s2.range_doppler(bad, radar)
    assert e.match(message)


def test_nan_is_refused(radar):
    adc = np.zeros((16, 48, 256), np.complex64)
    adc[3, 4, 5] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        r2s2.range_doppler(adc, radar)


@pytest.mark.parametrize("value", [np.nan, np.inf, complex(0, -np.inf)])
def test_non_finite_range_doppler_cells_are_named_by_power_and_fft_map(radar, value):
    # These two check their outputs rather than scanning the input; every non-finite cell still reaches them.
    rd = np.ones((16, radar.range_bins, radar.doppler_bins), np.complex64)
    rd[5, 17, 3] = value
    flat = (5 * radar.range_bins + 17) * radar.doppler_bins + 3
    for call in (lambda: r2s2.range_doppler_power(rd), lambda: r2s2.range_azimuth_map(rd, radar, "fft")):
        with pytest.raises(ValueError, match=f"rd: element {flat} is not finite"):
            call()
    # Finite values whose power overflows float32 are refused too, and said to be so.
    with pytest.raises(ValueError, match="overflows float32"):
        r2s2.range_doppler_power(np.full((2, 3, 4), 1e30, np.complex64))


def test_real_samples_and_complex_cubes_for_a_real_radar(radar):
    adc = r2s2.point_target_cube(radar, [point_target(radar)])
    assert np.all(adc.imag == 0)  # paper-16ch samples real
    assert np.array_equal(r2s2.range_doppler(adc.real.copy(), radar), r2s2.range_doppler(adc, radar))
    adc[0, 0, 0] += 1j
    with pytest.raises(ValueError, match="imaginary"):
        r2s2.range_doppler(adc, radar)


def test_strided_input_is_accepted(radar):
    adc = r2s2.point_target_cube(radar, [point_target(radar)])
    wide = np.zeros((16, 48, 512), np.complex64)
    wide[:, :, ::2] = adc
    view = wide[:, :, ::2]  # not C-contiguous
    assert np.array_equal(r2s2.range_doppler(view, radar), r2s2.range_doppler(adc, radar))


def test_inputs_are_not_copied_or_changed_and_out_is_filled_in_place(radar):
    adc = r2s2.point_target_cube(radar, [point_target(radar, 30, 2, -15.0)], noise_power=1e-6, seed=2)
    processor = r2s2.RangeDopplerProcessor(radar, threads=2)
    expected = processor.process(adc)
    out = np.full(expected.shape, np.nan, np.complex64)
    returned = processor.process(adc, out=out)
    assert returned is out  # written in place, no new array
    # FFTW picks its SIMD code by buffer alignment, and NumPy's out array need not be 64-byte aligned as
    # core's arrays are: the last bits may round differently, so compare to a few float32 ulps of the peak.
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-5 * np.abs(expected).max())
    with pytest.raises(ValueError, match=r"out: expected shape \(16, 128, 48\)"):
        processor.process(adc, out=np.zeros((16, 128, 47), np.complex64))
    with pytest.raises(ValueError, match="out: must be writeable"):
        frozen = np.zeros(expected.shape, np.complex64)
        frozen.flags.writeable = False
        processor.process(adc, out=frozen)
    # A baseline completes a copy: the caller's cube (viewed, not copied, on the way in) is left as it was.
    ula = r2s2.extract_ula(expected, radar)
    before = ula.copy()
    known = [6 <= c <= 9 for c in range(16)]
    r2s2.reconstruct_channels(ula, known, "zero_fill")
    assert np.array_equal(ula, before)


def test_stubs_name_every_exported_function():
    """The .pyi stubs editors complete from list every public name the module exports."""
    import ast
    import os
    stub = os.path.join(os.path.dirname(r2s2.__file__), "__init__.pyi")
    tree = ast.parse(open(stub).read())
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    stubbed |= {t.id for n in tree.body if isinstance(n, (ast.AnnAssign,)) for t in [n.target]}
    exported = {n for n in dir(r2s2) if not n.startswith("_") and n not in ("torch",)}
    assert exported - stubbed == set()
