#pragma once
// Shared by the tests that compare against numpy/scipy fixtures (tests/fixtures/*.json, written by
// the scripts in tools/): loading a fixture once, and printing a measured worst difference.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

#ifndef UNDERFOOT_FIXTURE_DIR
#define UNDERFOOT_FIXTURE_DIR "tests/fixtures"
#endif

namespace underfoot::testing {

/// The parsed tests/fixtures/<name>, read once per process; a missing file is a test failure
/// naming the path (and an empty object, so the test fails on its first lookup, not by crashing).
inline const nlohmann::json& LoadFixture(const std::string& name) {
  static std::mutex mu;
  static std::map<std::string, nlohmann::json> cache;
  const std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find(name);
  if (it == cache.end()) {
    const std::string path = std::string(UNDERFOOT_FIXTURE_DIR) + "/" + name;
    std::ifstream in(path);
    if (!in) {
      ADD_FAILURE() << "cannot open fixture " << path;
      it = cache.emplace(name, nlohmann::json::object()).first;
    } else {
      it = cache.emplace(name, nlohmann::json::parse(in)).first;
    }
  }
  return it->second;
}

/// A measured worst difference for the test report (RecordProperty), in scientific notation.
inline std::string Sci(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3e", v);
  return b;
}

}  // namespace underfoot::testing
