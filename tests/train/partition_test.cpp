#include <gtest/gtest.h>

#include <set>

#include "r2s2/core/error.h"
#include "r2s2/train/partition.h"

namespace r2s2::train {
namespace {

std::vector<int> range_of(int a, int b) {
  std::vector<int> v;
  for (int i = a; i < b; ++i) v.push_back(i);
  return v;
}

TEST(Partition, SuperResolutionTakesTheCentralChannels) {
  TaskConfig t;
  t.kind = TaskKind::SuperResolution;
  t.input_count = 4;
  Partition p = make_partition(t, 16);
  EXPECT_EQ(p.model_inputs, (std::vector<int>{6, 7, 8, 9}));
  std::vector<int> labels = range_of(0, 6);
  for (int i = 10; i < 16; ++i) labels.push_back(i);
  EXPECT_EQ(p.label_channels, labels);
  t.input_count = 8;
  p = make_partition(t, 16);
  EXPECT_EQ(p.model_inputs, range_of(4, 12));
  EXPECT_EQ(p.label_channels.size(), 8u);
  // 8-channel AWR1843 usrr ULA, central 4 predicting the outer 4 (issue 7's 2x setting).
  t.input_count = 4;
  p = make_partition(t, 8);
  EXPECT_EQ(p.model_inputs, (std::vector<int>{2, 3, 4, 5}));
  EXPECT_EQ(p.label_channels, (std::vector<int>{0, 1, 6, 7}));
}

TEST(Partition, SparseSpreadsInputsUniformly) {
  TaskConfig t;
  t.kind = TaskKind::Sparse;
  t.input_count = 4;
  Partition p = make_partition(t, 16);
  EXPECT_EQ(p.model_inputs, (std::vector<int>{0, 5, 10, 15}));  // paper Fig. 5: same aperture as the label
  EXPECT_EQ(p.label_channels.size(), 12u);
  p = make_partition(t, 8);
  EXPECT_EQ(p.model_inputs, (std::vector<int>{0, 2, 4, 6}));  // every other channel
  t.sparse_step = 3;
  p = make_partition(t, 16);
  EXPECT_EQ(p.model_inputs, (std::vector<int>{3, 6, 9, 12}));  // centred: 15 - 9 = 6 spare, 3 each side
}

TEST(Partition, ExplicitListsAndComplement) {
  TaskConfig t;
  t.kind = TaskKind::Explicit;
  t.input_channels = {9, 1, 4};
  Partition p = make_partition(t, 12);
  EXPECT_EQ(p.model_inputs, (std::vector<int>{1, 4, 9}));
  EXPECT_EQ(p.label_channels.size(), 9u);
  t.label_channels = {0, 2};
  p = make_partition(t, 12);
  EXPECT_EQ(p.label_channels, (std::vector<int>{0, 2}));
  // Channels neither in nor predicted stay out of the assembled array.
  int in_array = 0;
  for (bool b : p.in_array) in_array += b ? 1 : 0;
  EXPECT_EQ(in_array, 5);
  EXPECT_FALSE(p.in_array[3]);
}

TEST(Partition, MissingMasksAreSeededAndCoverOneToM) {
  TaskConfig t;
  t.kind = TaskKind::Missing;
  t.max_missing = 8;
  Partition p = make_partition(t, 16);
  EXPECT_EQ(p.model_inputs, range_of(0, 16));
  EXPECT_TRUE(p.label_channels.empty());
  std::set<int> counts;
  std::vector<int> hits(16, 0);
  constexpr int kDraws = 4000;
  for (int i = 0; i < kDraws; ++i) {
    const auto known = p.known_mask(mask_seed(3, 1, i));
    EXPECT_EQ(known, p.known_mask(mask_seed(3, 1, i)));  // same seed, same mask
    const auto labels = p.labels_for(known);
    counts.insert(static_cast<int>(labels.size()));
    for (int c : labels) ++hits[c];
  }
  EXPECT_EQ(counts, (std::set<int>{1, 2, 3, 4, 5, 6, 7, 8}));
  // Every position is missing equally often: mean count 4.5 of 16 -> 4000 * 4.5 / 16 = 1125 per position;
  // binomial standard deviation about 28, so +-150 is more than 5 sigma.
  constexpr double kExpected = kDraws * 4.5 / 16, kTolerance = 150;
  for (int c = 0; c < 16; ++c) EXPECT_NEAR(hits[c], kExpected, kTolerance) << "position " << c;
  EXPECT_NE(p.known_mask(mask_seed(3, 1, 5)), p.known_mask(mask_seed(3, 2, 5)));  // new mask each epoch (almost surely)
  for (int k = 1; k <= 15; ++k) EXPECT_EQ(p.labels_for(p.known_mask(11, k)).size(), static_cast<std::size_t>(k));
}

TEST(Partition, BadTasksAreRejected) {
  TaskConfig t;
  t.input_count = 16;
  EXPECT_THROW(make_partition(t, 16), Error);
  t.input_count = 0;
  EXPECT_THROW(make_partition(t, 16), Error);
  t = TaskConfig{};
  t.kind = TaskKind::Sparse;
  t.input_count = 4;
  t.sparse_step = 6;  // 3 * 6 = 18 > 15
  EXPECT_THROW(make_partition(t, 16), Error);
  t = TaskConfig{};
  t.kind = TaskKind::Missing;
  t.max_missing = 16;
  EXPECT_THROW(make_partition(t, 16), Error);
  t = TaskConfig{};
  t.kind = TaskKind::Explicit;
  t.input_channels = {1, 1};
  EXPECT_THROW(make_partition(t, 16), Error);
  t.input_channels = {1, 16};
  EXPECT_THROW(make_partition(t, 16), Error);
  t.input_channels = {1, 2};
  t.label_channels = {2};
  EXPECT_THROW(make_partition(t, 16), Error);
}

TEST(Partition, SeededShuffleIsAPermutation) {
  std::vector<int> v = range_of(0, 100), w = v;
  seeded_shuffle(v, 5);
  seeded_shuffle(w, 5);
  EXPECT_EQ(v, w);
  EXPECT_NE(v, range_of(0, 100));
  std::sort(v.begin(), v.end());
  EXPECT_EQ(v, range_of(0, 100));
}

}  // namespace
}  // namespace r2s2::train
