// Task partitions (partition.h): which ULA channels are inputs and which are predicted, and the
// seeded missing-channel masks.
#include "r2s2/train/partition.h"

#include <algorithm>
#include <set>
#include <sstream>

#include "r2s2/core/error.h"

namespace r2s2::train {

std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double unit_interval(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

std::uint64_t uniform_below(std::uint64_t& state, std::uint64_t bound) {
  const std::uint64_t limit = ~0ULL - (~0ULL % bound);
  std::uint64_t r;
  do {
    state = mix64(state);
    r = state;
  } while (r >= limit);
  return r % bound;
}

void seeded_shuffle(std::vector<int>& v, std::uint64_t seed) {
  std::uint64_t state = mix64(seed);
  for (std::size_t i = v.size(); i > 1; --i) {
    const std::size_t j = static_cast<std::size_t>(uniform_below(state, i));
    std::swap(v[i - 1], v[j]);
  }
}

std::uint64_t mask_seed(std::uint64_t run_seed, int epoch, int frame_index) {
  std::uint64_t h = mix64(run_seed ^ 0x6d61736bULL);  // "mask"
  h = mix64(h ^ static_cast<std::uint64_t>(static_cast<std::int64_t>(epoch)));
  return mix64(h ^ static_cast<std::uint64_t>(frame_index));
}

namespace {

std::string list_text(const std::vector<int>& v) {
  std::ostringstream s;
  s << "[";
  for (std::size_t i = 0; i < v.size(); ++i) s << (i ? " " : "") << v[i];
  s << "]";
  return s.str();
}

void check_positions(const std::vector<int>& v, int n, const std::string& key) {
  std::set<int> seen;
  for (int p : v) {
    if (p < 0 || p >= n)
      throw Error("task." + key + ": position " + std::to_string(p) + " is outside the " + std::to_string(n) +
                  "-channel ULA (0.." + std::to_string(n - 1) + ")");
    if (!seen.insert(p).second) throw Error("task." + key + ": position " + std::to_string(p) + " is listed twice");
  }
}

}  // namespace

Partition make_partition(const TaskConfig& task, int n) {
  if (n < 2) throw Error("partition: the radar's azimuth ULA has " + std::to_string(n) + " channels; at least 2 needed");
  Partition p;
  p.kind = task.kind;
  p.ula_channels = n;
  std::vector<int> inputs;
  const int k = task.input_count;
  auto check_k = [&] {
    if (k < 1 || k >= n)
      throw Error("task.input_count: " + std::to_string(k) + " input channels do not fit a " + std::to_string(n) +
                  "-channel ULA (need 1 <= K < N)");
  };
  switch (task.kind) {
    case TaskKind::SuperResolution: {
      check_k();
      const int first = (n - k) / 2;  // centred; an odd remainder puts the extra channel on the right
      for (int i = 0; i < k; ++i) inputs.push_back(first + i);
      break;
    }
    case TaskKind::Sparse: {
      check_k();
      if (k < 2) throw Error("task.input_count: sparse needs at least 2 input channels");
      const int step = task.sparse_step > 0 ? task.sparse_step : (n - 1) / (k - 1);
      if (step < 2 || step * (k - 1) > n - 1)
        throw Error("task.sparse_step: step " + std::to_string(step) + " with " + std::to_string(k) +
                    " inputs does not fit a " + std::to_string(n) + "-channel ULA (need 2 <= step <= (N-1)/(K-1))");
      const int first = (n - 1 - step * (k - 1)) / 2;
      for (int i = 0; i < k; ++i) inputs.push_back(first + i * step);
      break;
    }
    case TaskKind::Missing: {
      if (task.max_missing < 1 || task.max_missing >= n)
        throw Error("task.max_missing: " + std::to_string(task.max_missing) + " does not fit a " + std::to_string(n) +
                    "-channel ULA (need 1 <= M < N)");
      for (int i = 0; i < n; ++i) inputs.push_back(i);
      p.max_missing = task.max_missing;
      break;
    }
    case TaskKind::Explicit: {
      if (task.input_channels.empty()) throw Error("task.input_channels: explicit partition needs at least one input");
      check_positions(task.input_channels, n, "input_channels");
      check_positions(task.label_channels, n, "label_channels");
      inputs = task.input_channels;
      for (int l : task.label_channels)
        if (std::find(inputs.begin(), inputs.end(), l) != inputs.end())
          throw Error("task.label_channels: position " + std::to_string(l) + " is also an input");
      break;
    }
  }
  std::sort(inputs.begin(), inputs.end());
  p.model_inputs = inputs;
  p.in_array.assign(n, false);
  if (task.kind == TaskKind::Missing) {
    p.in_array.assign(n, true);
  } else {
    std::vector<int> labels = task.kind == TaskKind::Explicit ? task.label_channels : std::vector<int>{};
    if (labels.empty())
      for (int i = 0; i < n; ++i)
        if (std::find(inputs.begin(), inputs.end(), i) == inputs.end()) labels.push_back(i);
    if (labels.empty()) throw Error("task: the partition leaves no channel to predict");
    std::sort(labels.begin(), labels.end());
    p.label_channels = labels;
    for (int i : inputs) p.in_array[i] = true;
    for (int i : labels) p.in_array[i] = true;
  }
  return p;
}

std::vector<bool> Partition::known_mask(std::uint64_t seed, int fixed_missing) const {
  std::vector<bool> known(ula_channels, false);
  if (kind != TaskKind::Missing) {
    for (int i : model_inputs) known[i] = true;
    return known;
  }
  if (fixed_missing < 0 || fixed_missing >= ula_channels)
    throw Error("missing-channel count " + std::to_string(fixed_missing) + " must be in 1.." +
                std::to_string(ula_channels - 1));
  known.assign(ula_channels, true);
  std::uint64_t state = mix64(seed);
  auto below = [&](std::uint64_t bound) { return uniform_below(state, bound); };
  const int count = fixed_missing > 0 ? fixed_missing : 1 + static_cast<int>(below(static_cast<std::uint64_t>(max_missing)));
  // Partial Fisher-Yates: the first `count` of a random permutation are zeroed.
  std::vector<int> order(ula_channels);
  for (int i = 0; i < ula_channels; ++i) order[i] = i;
  for (int i = 0; i < count; ++i) {
    const int j = i + static_cast<int>(below(static_cast<std::uint64_t>(ula_channels - i)));
    std::swap(order[i], order[j]);
    known[order[i]] = false;
  }
  return known;
}

std::vector<int> Partition::labels_for(const std::vector<bool>& known) const {
  if (static_cast<int>(known.size()) != ula_channels)
    throw Error("partition: known mask has " + std::to_string(known.size()) + " entries, ULA has " +
                std::to_string(ula_channels));
  std::vector<int> out;
  for (int i = 0; i < ula_channels; ++i)
    if (in_array[i] && !known[i]) out.push_back(i);
  return out;
}

std::string Partition::describe() const {
  std::ostringstream s;
  s << task_name(kind) << ": ";
  if (kind == TaskKind::Missing)
    s << "all " << ula_channels << " channels in, 1.." << max_missing << " zeroed at random and predicted";
  else
    s << "input " << list_text(model_inputs) << " -> predict " << list_text(label_channels) << " of " << ula_channels;
  return s.str();
}

}  // namespace r2s2::train
