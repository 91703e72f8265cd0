#pragma once
// The shared problem of tests/fixtures/detectors.json (tools/make_detector_fixture.py), for the
// MLP, logistic regression, decision tree and xgboost tests.
#include <cstdint>
#include <string>
#include <vector>

#include "../support/fixture.hpp"

namespace underfoot::models::train::detector_testing {

struct Data {
  std::size_t dim = 0, num_classes = 0;
  std::vector<double> train_x, test_x;  // row-major
  std::vector<std::int32_t> train_y, test_y;
  [[nodiscard]] std::size_t TrainRows() const { return train_y.size(); }
  [[nodiscard]] std::size_t TestRows() const { return test_y.size(); }
  [[nodiscard]] std::span<const double> TestRow(std::size_t r) const { return {test_x.data() + r * dim, dim}; }
};

inline Data LoadData(const nlohmann::json& j) {
  Data d;
  d.num_classes = j.at("num_classes").get<std::size_t>();
  for (const auto& row : j.at("train_x")) {
    d.dim = row.size();
    for (const auto& v : row) d.train_x.push_back(v.get<double>());
  }
  for (const auto& row : j.at("test_x")) {
    for (const auto& v : row) d.test_x.push_back(v.get<double>());
  }
  d.train_y = j.at("train_y").get<std::vector<std::int32_t>>();
  d.test_y = j.at("test_y").get<std::vector<std::int32_t>>();
  return d;
}

inline const nlohmann::json& Fixture() { return underfoot::testing::LoadFixture("detectors.json"); }

}  // namespace underfoot::models::train::detector_testing
