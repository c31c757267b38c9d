// Data-parallel training: two processes on loopback (Gloo, TCPStore rendezvous) against one process.
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <thread>

#include "checkpoint_io.h"
#include "r2s2/train/trainer.h"
#include "train_test_util.h"

extern char** environ;

namespace r2s2::train {
namespace {

int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  const int port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

pid_t spawn_rank(int rank, int port, const std::string& data, const std::string& out) {
  std::vector<std::string> env_strings;
  for (char** e = environ; *e; ++e) {
    const std::string s(*e);
    if (s.rfind("RANK=", 0) && s.rfind("WORLD_SIZE=", 0) && s.rfind("MASTER_", 0)) env_strings.push_back(s);
  }
  env_strings.push_back("MASTER_ADDR=127.0.0.1");
  env_strings.push_back("MASTER_PORT=" + std::to_string(port));
  env_strings.push_back("RANK=" + std::to_string(rank));
  env_strings.push_back("WORLD_SIZE=2");
  std::vector<char*> envp;
  for (auto& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::string exe = R2S2_DDP_WORKER, a1 = data, a2 = out;
  std::vector<char*> argv = {exe.data(), a1.data(), a2.data(), nullptr};
  pid_t pid = 0;
  if (::posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), envp.data()) != 0) return -1;
  return pid;
}

// Waits for a child up to a deadline; kills it past that. Returns its exit status or -1.
int wait_for(pid_t pid, std::chrono::steady_clock::time_point deadline) {
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return -1;
}

TEST(DataParallel, TwoRanksMatchOneProcess) {
  const RadarConfig radar = test::tiny_radar();
  test::TinyDatasetSpec spec;
  spec.train_frames = 8;
  spec.val_frames = 2;
  const std::string data = test::write_tiny_dataset(test::temp_dir("ddp_data"), radar, spec);

  TrainOptions single;
  single.dataset_dir = data;
  single.out_dir = test::temp_dir("ddp_single");
  single.config = test::ddp_config();
  single.quiet = true;
  const TrainSummary one = train_model(single);

  const int port = free_port();
  const std::string out0 = test::temp_dir("ddp_rank0"), out1 = test::temp_dir("ddp_rank1");
  const pid_t p0 = spawn_rank(0, port, data, out0), p1 = spawn_rank(1, port, data, out1);
  ASSERT_GT(p0, 0);
  ASSERT_GT(p1, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  EXPECT_EQ(wait_for(p0, deadline), 0);
  EXPECT_EQ(wait_for(p1, deadline), 0);

  auto r0 = detail::load_checkpoint(out0 + "/last.pt"), r1 = detail::load_checkpoint(out1 + "/last.pt");
  auto s = detail::load_checkpoint(one.last_path);
  // Ranks apply the same all-reduced gradient to the same broadcast weights: bit-identical.
  for (const auto& [name, t] : r0.model) EXPECT_TRUE(torch::equal(t, r1.model.at(name))) << name;
  // Against one process only the summation order differs. Adam divides by sqrt(v), so a component whose
  // gradient is pure rounding noise may step by up to lr the other way each step: bound 2 lr steps. The
  // bulk of the weights agree to float rounding.
  const double steps = static_cast<double>(r0.adam_step);
  const double bound = 2.0 * single.config.optimizer.lr_start * steps;
  double max_diff = 0, sum_diff = 0, count = 0;
  for (const auto& [name, t] : r0.model) {
    auto d = (t - s.model.at(name)).abs();
    max_diff = std::max(max_diff, d.max().item<double>());
    sum_diff += d.sum().item<double>();
    count += static_cast<double>(d.numel());
  }
  std::cout << "two ranks vs one process: max |dw| " << max_diff << ", mean " << sum_diff / count << "\n";
  EXPECT_EQ(r0.adam_step, s.adam_step);
  EXPECT_LE(max_diff, bound);
  constexpr double kMeanTol = 1e-6;  // float32 rounding differences, averaged over all weights
  EXPECT_LE(sum_diff / count, kMeanTol);
  ASSERT_EQ(r0.info.step_losses.size(), s.info.step_losses.size());
  constexpr double kLossRelTol = 1e-4;  // same computation, different summation order
  for (std::size_t i = 0; i < s.info.step_losses.size(); ++i)
    EXPECT_NEAR(r0.info.step_losses[i][0], s.info.step_losses[i][0], kLossRelTol * s.info.step_losses[i][0]);
}

}  // namespace
}  // namespace r2s2::train
