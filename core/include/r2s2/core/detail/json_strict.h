#pragma once
// Strict JSON object reading shared by every r2s2 config loader (core, sim, train): a missing required key, a
// wrong type or an unknown key is an r2s2::Error naming source and key.
//
// Internal to the r2s2 libraries, not installed: it exposes nlohmann::json, which r2s2's public headers never do.
// A target that includes it links r2s2::core_detail (core/CMakeLists.txt), which brings nlohmann_json.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "r2s2/core/error.h"

namespace r2s2::detail {

using nlohmann::json;

class ObjectReader {
 public:
  ObjectReader(const json& object, std::string source, std::string prefix)
      : object_(object), source_(std::move(source)), prefix_(std::move(prefix)) {
    if (!object_.is_object()) fail("", "must be a JSON object");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& reason) const {
    std::string where = key.empty() ? prefix_ : qualified(key);
    throw Error(source_ + ": " + (where.empty() ? std::string("document") : "key '" + where + "'") + ": " + reason);
  }

  std::string qualified(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  const std::string& source() const { return source_; }
  bool has(const std::string& key) const { return object_.contains(key); }

  const json& raw(const std::string& key) {
    if (!object_.contains(key)) fail(key, "is required but missing");
    used_.insert(key);
    return object_.at(key);
  }

  template <class T>
  T get(const std::string& key) {
    const json& v = raw(key);
    try {
      check_kind<T>(v, key);
      return v.get<T>();
    } catch (const json::exception& e) {
      fail(key, std::string("has the wrong type (") + e.what() + ")");
    }
  }

  template <class T>
  T get_or(const std::string& key, const T& fallback) {
    if (!object_.contains(key)) return fallback;
    return get<T>(key);
  }

  ObjectReader child(const std::string& key) { return ObjectReader(raw(key), source_, qualified(key)); }

  // Every key not read is an error (Mitsuba-style strictness).
  void finish() const {
    for (auto it = object_.begin(); it != object_.end(); ++it)
      if (!used_.count(it.key())) fail(it.key(), "is not a known key");
  }

 private:
  template <class T>
  void check_kind(const json& v, const std::string& key) const {
    if constexpr (std::is_same_v<T, bool>) {
      if (!v.is_boolean()) fail(key, "must be a boolean");
    } else if constexpr (std::is_integral_v<T>) {
      if (!v.is_number_integer()) fail(key, "must be an integer");
      // nlohmann converts out-of-range integers silently (2^40 into an int gives 0), so range-check first.
      const bool fits = v.is_number_unsigned()
                            ? v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<T>::max())
                            : (v.get<std::int64_t>() >= static_cast<std::int64_t>(std::numeric_limits<T>::min()) &&
                               (v.get<std::int64_t>() < 0 ||
                                static_cast<std::uint64_t>(v.get<std::int64_t>()) <=
                                    static_cast<std::uint64_t>(std::numeric_limits<T>::max())));
      if (!fits)
        fail(key, "is " + v.dump() + ", outside the range of " + (std::is_signed_v<T> ? "a signed " : "an unsigned ") +
                      std::to_string(8 * sizeof(T)) + "-bit integer");
    } else if constexpr (std::is_floating_point_v<T>) {
      if (!v.is_number()) fail(key, "must be a number");
      if (v.is_number_float() && !std::isfinite(v.get<double>())) fail(key, "must be finite");
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!v.is_string()) fail(key, "must be a string");
    } else if constexpr (is_vector<T>::value) {
      // Element by element: nlohmann converts [1e300] into a std::vector<int> with undefined behaviour
      // (found by fuzz_radar_config under UBSan).
      if (!v.is_array()) fail(key, "must be an array");
      for (std::size_t i = 0; i < v.size(); ++i) check_kind<typename T::value_type>(v[i], key + "[" + std::to_string(i) + "]");
    }
  }

  template <class T>
  struct is_vector : std::false_type {};
  template <class E, class A>
  struct is_vector<std::vector<E, A>> : std::true_type {};

  const json& object_;
  std::string source_;
  std::string prefix_;
  std::set<std::string> used_;
};

// Parses text as JSON, turning parse errors into r2s2::Error naming the source.
json parse_json(const std::string& text, const std::string& source);
json read_json_file(const std::string& path);

}  // namespace r2s2::detail
