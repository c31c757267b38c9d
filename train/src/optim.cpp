// Adam with the cosine learning-rate schedule, written out so its state saves and resumes exactly.
#include "optim.h"

#include <cmath>

#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"

namespace r2s2::train::detail {

Adam::Adam(std::vector<std::pair<std::string, torch::Tensor>> params, const OptimizerConfig& config)
    : params_(std::move(params)), config_(config) {
  for (const auto& p : params_) {
    exp_avg_.push_back(torch::zeros_like(p.second));
    exp_avg_sq_.push_back(torch::zeros_like(p.second));
  }
}

void Adam::step(double lr) {
  torch::NoGradGuard no_grad;
  ++steps_;
  const double b1 = config_.beta1, b2 = config_.beta2;
  const double bias1 = 1.0 - std::pow(b1, static_cast<double>(steps_));
  const double bias2 = 1.0 - std::pow(b2, static_cast<double>(steps_));
  for (std::size_t i = 0; i < params_.size(); ++i) {
    torch::Tensor& p = params_[i].second;
    torch::Tensor g = p.grad().defined() ? p.grad() : torch::zeros_like(p);
    if (config_.weight_decay > 0) g = g.add(p, config_.weight_decay);
    exp_avg_[i].mul_(b1).add_(g, 1.0 - b1);
    exp_avg_sq_[i].mul_(b2).addcmul_(g, g, 1.0 - b2);
    auto denom = (exp_avg_sq_[i].sqrt() / std::sqrt(bias2)).add_(config_.eps);
    p.addcdiv_(exp_avg_[i], denom, -lr / bias1);
  }
}

std::map<std::string, torch::Tensor> Adam::state() const {
  std::map<std::string, torch::Tensor> out;
  for (std::size_t i = 0; i < params_.size(); ++i) {
    out[params_[i].first + ".exp_avg"] = exp_avg_[i];
    out[params_[i].first + ".exp_avg_sq"] = exp_avg_sq_[i];
  }
  return out;
}

void Adam::load_state(const std::map<std::string, torch::Tensor>& state, std::int64_t steps) {
  torch::NoGradGuard no_grad;
  for (std::size_t i = 0; i < params_.size(); ++i) {
    for (auto [suffix, target] : {std::pair<const char*, torch::Tensor*>{".exp_avg", &exp_avg_[i]},
                                  {".exp_avg_sq", &exp_avg_sq_[i]}}) {
      auto it = state.find(params_[i].first + suffix);
      if (it == state.end()) throw Error("checkpoint: optimizer state lacks '" + params_[i].first + suffix + "'");
      if (it->second.sizes() != target->sizes())
        throw Error("checkpoint: optimizer state '" + params_[i].first + suffix + "' has the wrong shape");
      target->copy_(it->second);
    }
  }
  steps_ = steps;
}

double cosine_lr(const OptimizerConfig& c, std::int64_t step, std::int64_t total) {
  if (total <= 1) return c.lr_start;
  const double t = static_cast<double>(std::min(step, total - 1)) / static_cast<double>(total - 1);
  return c.lr_end + 0.5 * (c.lr_start - c.lr_end) * (1.0 + std::cos(kPi * t));
}

}  // namespace r2s2::train::detail
