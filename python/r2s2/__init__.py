"""r2s2: learned radar super-resolution (R2-S2). The C++ core on NumPy arrays.

Axis orders are those of docs/conventions.md: ADC cubes (virtual channel, chirp, sample), range-Doppler cubes
(virtual channel, range bin, Doppler bin) with Doppler fftshifted, all complex64. SI units throughout.
"""
from ._r2s2 import (  # noqa: F401
    __version__,
    CaptureDescription,
    Model,
    import_capture,
    read_capture_frame,
    Dataset,
    Error,
    RadarConfig,
    RangeDopplerProcessor,
    baseline_names,
    birds_eye,
    build_dataset,
    generate_scene,
    simulate,
    cfar,
    estimate_azimuths,
    extract_ula,
    point_target_cube,
    range_azimuth_map,
    range_doppler,
    range_doppler_power,
    reconstruct_channels,
    reconstruction_metrics,
    save_dataset,
    write_dataset_frame,
)


def _iterate(dataset):
    """Frames of a Dataset in manifest order."""
    for i in range(len(dataset)):
        yield dataset[i]
