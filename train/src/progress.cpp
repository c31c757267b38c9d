// The training progress bar and its ETA (progress.h): a live bar on a terminal, plain lines elsewhere.
#include "progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace r2s2::train::detail {

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  char buf[64];
  const long t = static_cast<long>(s + 0.5);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60) std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}

ProgressBar::ProgressBar(bool enabled, int line_every)
    : enabled_(enabled), tty_(::isatty(2) != 0), line_every_(line_every > 0 ? line_every : 10) {}

void ProgressBar::update(int epoch, int epochs, int step, int steps, double loss, double step_seconds,
                         double remaining_steps) {
  if (!enabled_) return;
  // Exponential mean of the step time so the ETA settles quickly but follows changes.
  mean_step_ = seen_ == 0 ? step_seconds : 0.9 * mean_step_ + 0.1 * step_seconds;
  ++seen_;
  const bool last = step == steps;
  if (!tty_ && !last && step % line_every_ != 0) return;
  constexpr int kWidth = 24;
  const int filled = steps > 0 ? static_cast<int>(kWidth * static_cast<double>(step) / steps) : kWidth;
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.append(static_cast<std::size_t>(kWidth - filled), '.');
  std::fprintf(stderr, "%sepoch %d/%d [%s] %d/%d loss %.4g step %.3gs ETA %s%s", tty_ ? "\r" : "", epoch, epochs,
               bar.c_str(), step, steps, loss, step_seconds, format_duration(mean_step_ * remaining_steps).c_str(),
               tty_ ? "\033[K" : "\n");
  std::fflush(stderr);
}

void ProgressBar::finish_epoch(const std::string& summary) {
  if (!enabled_) return;
  std::fprintf(stderr, "%s%s\n", tty_ ? "\r\033[K" : "", summary.c_str());
  std::fflush(stderr);
}

}  // namespace r2s2::train::detail
