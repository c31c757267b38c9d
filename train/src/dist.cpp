// The only file that sees c10d and Gloo.
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO 1
#endif
#include "dist.h"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <chrono>
#include <cstdlib>
#include <string>

#include "r2s2/core/error.h"

namespace r2s2::train::detail {

namespace {

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? std::string(v) : std::string();
}

int env_int(const char* name, int lo, int hi) {
  const std::string v = env(name);
  try {
    std::size_t used = 0;
    const long x = std::stol(v, &used);
    if (used != v.size() || x < lo || x > hi) throw std::invalid_argument("range");
    return static_cast<int>(x);
  } catch (const std::exception&) {
    throw Error("environment variable " + std::string(name) + "='" + v + "' must be an integer in " +
                std::to_string(lo) + ".." + std::to_string(hi));
  }
}

class GlooGroup : public ProcessGroup {
 public:
  GlooGroup(const std::string& addr, int port, int rank, int world, double timeout_s) : rank_(rank), world_(world) {
    try {
      c10d::TCPStoreOptions so;
      so.port = static_cast<std::uint16_t>(port);
      so.isServer = rank == 0;
      so.numWorkers = world;
      so.waitWorkers = true;
      so.timeout = std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
      store_ = c10::make_intrusive<c10d::TCPStore>(addr, so);
      auto opts = c10d::ProcessGroupGloo::Options::create();
      opts->timeout = std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
      opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname(addr));
      group_ = c10::make_intrusive<c10d::ProcessGroupGloo>(store_, rank, world, opts);
    } catch (const std::exception& e) {
      throw Error("data-parallel rendezvous at " + addr + ":" + std::to_string(port) + " (rank " +
                  std::to_string(rank) + " of " + std::to_string(world) + ") failed: " + e.what());
    }
  }
  int rank() const override { return rank_; }
  int world_size() const override { return world_; }
  void allreduce_sum(torch::Tensor& t) override {
    std::vector<at::Tensor> v{t};
    group_->allreduce(v)->wait();
  }
  void broadcast(torch::Tensor& t) override {
    std::vector<at::Tensor> v{t};
    group_->broadcast(v)->wait();
  }
  void barrier() override { group_->barrier()->wait(); }

 private:
  int rank_, world_;
  c10::intrusive_ptr<c10d::TCPStore> store_;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group_;
};

}  // namespace

std::unique_ptr<ProcessGroup> process_group_from_environment(double timeout_s) {
  if (env("WORLD_SIZE").empty()) return nullptr;
  const int world = env_int("WORLD_SIZE", 1, 65536);
  if (world == 1) return nullptr;
  for (const char* name : {"MASTER_ADDR", "MASTER_PORT", "RANK"})
    if (env(name).empty())
      throw Error("WORLD_SIZE=" + std::to_string(world) + " but " + name +
                  " is not set (data-parallel training needs MASTER_ADDR, MASTER_PORT, RANK, WORLD_SIZE)");
  const int rank = env_int("RANK", 0, world - 1);
  const int port = env_int("MASTER_PORT", 1, 65535);
  return std::make_unique<GlooGroup>(env("MASTER_ADDR"), port, rank, world, timeout_s);
}

}  // namespace r2s2::train::detail
