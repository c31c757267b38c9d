// A checkpoint refuses a radar whose channel layout differs from its training radar's.
#include <gtest/gtest.h>

#include "r2s2/core/radar_config.h"
#include "r2s2/train/reconstructor.h"

namespace r2s2::train {
namespace {

RadarConfig preset(const std::string& name) {
  return load_radar_config(std::string(R2S2_SOURCE_DIR) + "/configs/radars/" + name + ".json");
}

TEST(RadarMatch, SameLayoutMatchesEvenWithAnotherWaveform) {
  const RadarConfig a = preset("paper-16ch");
  RadarConfig b = a;
  b.name = "renamed";
  b.waveform.chirp_loops_per_frame *= 2;  // frame length is not part of the array layout
  EXPECT_EQ(ula_layout_difference(a, a), "");
  EXPECT_EQ(ula_layout_difference(a, b), "");
}

TEST(RadarMatch, SizeSpacingAndTdmSlotsAreChecked) {
  const RadarConfig a = preset("paper-16ch");
  EXPECT_NE(ula_layout_difference(a, preset("awr1843-usrr")).find("channels"), std::string::npos);

  RadarConfig wide = a;  // the same elements at 1.5x the spacing
  for (auto& p : wide.array.rx_positions_m) p[0] *= 1.5;
  for (auto& p : wide.array.tx_positions_m) p[0] *= 1.5;
  EXPECT_NE(ula_layout_difference(a, wide).find("spacing"), std::string::npos);

  RadarConfig swapped = a;  // Tx fired in the other order: the ULA halves swap TDM slots
  swapped.array.tdm_tx_order = {1, 0};
  EXPECT_NE(ula_layout_difference(a, swapped).find("TDM slot"), std::string::npos);
}

}  // namespace
}  // namespace r2s2::train
