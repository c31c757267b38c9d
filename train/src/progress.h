#pragma once
// A one-line progress bar on stderr: epoch, steps, loss, step time and ETA. On a terminal it redraws in
// place; otherwise it prints a line every `line_every` steps so logs stay readable.
#include <chrono>
#include <string>

namespace r2s2::train::detail {

class ProgressBar {
 public:
  ProgressBar(bool enabled, int line_every);
  // step: 1-based step within the epoch; remaining_steps: steps left in the whole run after this one.
  void update(int epoch, int epochs, int step, int steps, double loss, double step_seconds, double remaining_steps);
  void finish_epoch(const std::string& summary);

 private:
  bool enabled_, tty_;
  int line_every_;
  double mean_step_ = 0;
  int seen_ = 0;
};

std::string format_duration(double seconds);  // "1h02m", "3m07s", "12s"

}  // namespace r2s2::train::detail
