#pragma once
// Shared by the r2s2 fuzz targets: which outcomes of an input are normal, property checks, scratch files.
//
// Policy (tests/fuzz/README.md): r2s2::Error is the documented answer to bad input, so it is a normal outcome.
// Every other exception escaping the API is a finding, std::bad_alloc and std::length_error included: r2s2
// promises to check sizes before it allocates, so an allocation failure means a size was trusted.
#include <cxxabi.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <typeinfo>

#include "r2s2/core/error.h"

namespace r2s2::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "\n==r2s2-fuzz== FINDING: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();  // libFuzzer's deadly-signal handler saves the input and prints the stack
}

inline std::string type_name(const std::type_info& t) {
  int status = 0;
  std::unique_ptr<char, void (*)(void*)> p(abi::__cxa_demangle(t.name(), nullptr, nullptr, &status), std::free);
  return status == 0 && p ? std::string(p.get()) : std::string(t.name());
}

// Exceptions a run tolerates although they are findings: R2S2_FUZZ_TOLERATE lists substrings of
// "demangled type: what()", comma-separated (e.g. "out_of_range.406"). Only for fuzzing past a known,
// reported finding until its fix lands; never set by default.
inline bool tolerated(const std::string& report) {
  static const std::string list = [] {
    const char* env = std::getenv("R2S2_FUZZ_TOLERATE");
    return std::string(env ? env : "");
  }();
  std::size_t pos = 0;
  while (pos < list.size()) {
    const std::size_t comma = std::min(list.find(',', pos), list.size());
    const std::string item = list.substr(pos, comma - pos);
    if (!item.empty() && report.find(item) != std::string::npos) {
      static bool said = false;
      if (!said) std::fprintf(stderr, "==r2s2-fuzz== tolerating %s (R2S2_FUZZ_TOLERATE)\n", report.c_str());
      said = true;
      return true;
    }
    pos = comma + 1;
  }
  return false;
}

// Runs the body on one input: r2s2::Error is fine, anything else is reported as a finding.
template <class F>
int run_input(F&& body) {
  try {
    body();
  } catch (const r2s2::Error& e) {
    // Documented rejection of bad input. R2S2_FUZZ_VERBOSE=1 says why (to check that seeds are accepted).
    static const bool verbose = std::getenv("R2S2_FUZZ_VERBOSE") != nullptr;
    if (verbose) std::fprintf(stderr, "==r2s2-fuzz== rejected: %s\n", e.what());
  } catch (const std::exception& e) {
    const std::string report = type_name(typeid(e)) + ": " + e.what();
    if (!tolerated(report)) finding("uncaught " + report + " (only r2s2::Error is documented)");
  } catch (...) {
    finding("uncaught exception of a non-std type");
  }
  return 0;
}

// A step that must not fail once the input has been accepted (e.g. re-reading what r2s2 itself wrote).
template <class F>
auto must_succeed(const char* what, F&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const std::exception& e) {
    finding(std::string(what) + " threw " + type_name(typeid(e)) + ": " + e.what());
  }
}

inline void check(bool ok, const std::string& what) {
  if (!ok) finding("property violated: " + what);
}

// Source tree (for inputs that name repository files, e.g. a capture's radar preset): $R2S2_SOURCE_DIR or
// the tree this binary was configured from.
inline std::string source_dir() {
  const char* env = std::getenv("R2S2_SOURCE_DIR");
  if (env && *env) return env;
#ifdef R2S2_FUZZ_SOURCE_DIR
  return R2S2_FUZZ_SOURCE_DIR;
#else
  return ".";
#endif
}

// A private directory per process (so parallel fuzzers never share files), removed at normal exit.
inline const std::string& scratch_dir() {
  static const std::string dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::string templ = std::string(base && *base ? base : "/tmp") + "/r2s2-fuzz-XXXXXX";
    if (!::mkdtemp(templ.data())) finding("cannot create a scratch directory under /tmp");
    static std::string removed_at_exit;
    removed_at_exit = templ;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(removed_at_exit, ec);
    });
    return templ;
  }();
  return dir;
}

// Writes bytes to a scratch file (no fsync: the file lives for one input) and returns its path.
inline std::string write_scratch(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch_dir() + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) finding("cannot write scratch file " + path);
  if (size > 0 && std::fwrite(data, 1, size, f) != size) finding("short write to scratch file " + path);
  std::fclose(f);
  return path;
}

// Reads fixed-size fields off the front of an input (zero once it runs out), for targets whose input is a
// small header of parameters followed by a payload.
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : p_(data), left_(size) {}
  std::uint8_t byte() {
    if (left_ == 0) return 0;
    --left_;
    return *p_++;
  }
  const std::uint8_t* rest() const { return p_; }
  std::size_t rest_size() const { return left_; }

 private:
  const std::uint8_t* p_;
  std::size_t left_;
};

}  // namespace r2s2::fuzz
