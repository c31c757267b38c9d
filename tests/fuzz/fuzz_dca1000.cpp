// Fuzz target: the DCA1000 frame decoder: decode_adc_stream on the raw bytes, and CaptureRecording (plain and
// "Raw" packet files: packet indexing, lost-packet fill, frame cutting) reading frames from them.
//
// Input: an 8-byte header choosing the sample format, a small radar and the recording layout, then the
// recording bytes. The radar is built here, so every input reaches the decoder instead of the JSON reader.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_common.h"
#include "r2s2/core/capture.h"
#include "r2s2/core/ti_import.h"

namespace {

// A valid radar of ntx x nrx channels (a filled ULA), `loops` loops and `samples` samples per chirp.
r2s2::RadarConfig small_radar(int ntx, int nrx, int loops, int samples, r2s2::Sampling sampling, int adc_bits,
                              bool reversed_order) {
  r2s2::RadarConfig r;
  r.name = "fuzz";
  r.waveform.sampling = sampling;
  r.waveform.samples_per_chirp = samples;
  r.waveform.chirp_loops_per_frame = loops;
  r.waveform.sample_rate_hz = 10e6;
  r.waveform.adc_start_time_s = 1e-6;
  r.waveform.idle_time_s = 5e-6;
  r.waveform.ramp_end_time_s = r.waveform.adc_start_time_s + samples / r.waveform.sample_rate_hz + 1e-6;
  r.hardware.adc_bits = adc_bits;
  const double half_wave = 0.5 * 3.9e-3;
  for (int rx = 0; rx < nrx; ++rx) r.array.rx_positions_m.push_back({rx * half_wave, 0, 0});
  for (int tx = 0; tx < ntx; ++tx) {
    r.array.tx_positions_m.push_back({tx * nrx * half_wave, 0, 0});
    r.array.tdm_tx_order.push_back(reversed_order ? ntx - 1 - tx : tx);
  }
  return r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  r2s2::fuzz::ByteReader in(data, size);
  const std::uint8_t h0 = in.byte(), h1 = in.byte(), h2 = in.byte(), h3 = in.byte(), h4 = in.byte(), h5 = in.byte(),
                     h6 = in.byte(), h7 = in.byte();
  r2s2::SampleFormat format;
  format.layout = (h0 & 1) ? r2s2::LvdsLayout::FourLane : r2s2::LvdsLayout::TwoLane;
  format.sampling = (h0 & 2) ? r2s2::Sampling::Real : r2s2::Sampling::Complex;
  format.iq_swap = format.sampling == r2s2::Sampling::Complex && (h0 & 4);
  format.offset_binary = (h0 & 8) != 0;
  static const int kBits[4] = {16, 14, 12, 16};
  format.adc_bits = kBits[(h0 >> 4) & 3];
  const bool raw_packets = (h0 & 64) != 0;
  const int ntx = 1 + h1 % 3, nrx = 1 + (h1 >> 2) % 4, loops = 1 + (h1 >> 4) % 4;
  const int samples = 2 * (1 + h2 % 16);

  const std::uint8_t* payload = in.rest();
  const std::size_t payload_size = in.rest_size();
  return r2s2::fuzz::run_input([&] {
    // The decoder alone, on as many whole chirps as the payload holds (or on all of it, to hit the size check).
    const int chirps = loops * ntx;
    const std::size_t need = r2s2::adc_stream_bytes(format, chirps, nrx, samples);
    try {
      const auto cube = r2s2::decode_adc_stream(payload, payload_size >= need ? need : payload_size,
                                                format, chirps, nrx, samples);
      const float limit = static_cast<float>(1 << (format.adc_bits - 1));
      for (std::size_t i = 0; i < cube.size(); ++i)
        r2s2::fuzz::check(std::abs(cube.data()[i].real()) <= limit && std::abs(cube.data()[i].imag()) <= limit,
                          "decoded ADC sample outside the ADC range");
    } catch (const r2s2::Error&) {
    }

    r2s2::CaptureDescription c;
    c.name = "fuzz";
    c.format = format;
    c.recording.files = r2s2::fuzz::scratch_dir() + "/rec_*.bin";
    c.recording.file_format = raw_packets ? r2s2::RecordingFileFormat::Dca1000RawPackets
                                          : r2s2::RecordingFileFormat::Plain;
    c.recording.packet_payload_bytes = 2 * (1 + h3 % 128);
    c.recording.byte_offset = h4 % 64;
    c.recording.expected_frames = (h5 >> 1) % 4;
    const bool two_subframes = (h5 & 1) != 0;
    r2s2::CaptureSubframe a;
    a.name = "a";
    a.radar = small_radar(ntx, nrx, loops, samples, format.sampling, format.adc_bits, (h0 & 128) != 0);
    c.subframes.push_back(a);
    if (two_subframes) {
      r2s2::CaptureSubframe b;
      b.name = "b";
      b.radar = small_radar(1 + h6 % 3, 1 + (h6 >> 2) % 4, 1, 2 * (1 + (h6 >> 4) % 8), format.sampling,
                            format.adc_bits, false);
      c.subframes.push_back(b);
    }
    // The payload as one file, or split into two (a packet header may then straddle the files).
    const std::size_t split = (h7 & 128) ? payload_size * (h7 & 127) / 127 : payload_size;
    (void)r2s2::fuzz::write_scratch("rec_0.bin", payload, split);
    if (split < payload_size) (void)r2s2::fuzz::write_scratch("rec_1.bin", payload + split, payload_size - split);
    else std::remove((r2s2::fuzz::scratch_dir() + "/rec_1.bin").c_str());

    const r2s2::CaptureRecording rec(c);
    const int frames = rec.complete_frames();
    r2s2::fuzz::check(frames >= 1, "CaptureRecording accepted a recording without a complete frame");
    r2s2::fuzz::check(c.recording.byte_offset + static_cast<std::size_t>(frames) * c.frame_bytes() +
                              rec.trailing_bytes() == rec.data_stream_bytes(),
                      "complete_frames x frame_bytes + trailing bytes differs from the data stream length");
    for (int f : {0, frames / 2, frames - 1}) {
      (void)rec.frame_has_lost_data(f);
      for (std::size_t s = 0; s < c.subframes.size(); ++s) {
        const r2s2::AdcCube cube = rec.read_frame(f, s);
        const r2s2::RadarConfig& radar = c.subframes[s].radar;
        r2s2::fuzz::check(cube.dim(0) == static_cast<std::size_t>(radar.num_virtual_channels()) &&
                              cube.dim(1) == static_cast<std::size_t>(radar.waveform.chirp_loops_per_frame) &&
                              cube.dim(2) == static_cast<std::size_t>(radar.waveform.samples_per_chirp),
                          "read_frame returned a cube of the wrong shape");
      }
    }
  });
}
