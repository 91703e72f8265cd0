#pragma once
/// A block's parameters, declared once (docs/architecture.md, "Blocks"). A block's parameter
/// struct lists its fields to a ConfigVisitor by a free function `Describe(Params&, ConfigVisitor&)`;
/// each reader of parameters is a visitor over that one list: a recipe's table (pipelines'
/// TomlConfigReader: every key checked, errors naming "file:line: table.key"), its [quick] table,
/// `--set`, a model file's "params" object (classifier.cpp), and the key list of the docs
/// (`underfoot recipes --keys NAME`). Drake declares a System's parameters the same way: one
/// declaration, many readers. The interface sits with the trainers, the lowest layer whose blocks
/// (the models) declare parameters.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace underfoot::models::train {

class ConfigVisitor {
 public:
  ConfigVisitor() = default;
  ConfigVisitor(const ConfigVisitor&) = delete;
  ConfigVisitor& operator=(const ConfigVisitor&) = delete;
  virtual ~ConfigVisitor() = default;

  /// The fields after this call belong to the recipe table `name` ("simulator", "study", ...),
  /// until the next Table call. `doc` is one line saying what the table configures.
  virtual void Table(std::string_view name, std::string_view doc) = 0;

  virtual void Count(std::string_view key, std::size_t& value, std::size_t lo, std::size_t hi,
                     std::string_view doc) = 0;
  virtual void Integer(std::string_view key, int& value, int lo, int hi, std::string_view doc) = 0;
  virtual void Seed(std::string_view key, std::uint64_t& value, std::string_view doc) = 0;
  /// A finite number in [lo, hi].
  virtual void Real(std::string_view key, double& value, double lo, double hi, std::string_view doc) = 0;
  /// A finite number in (0, hi].
  virtual void Positive(std::string_view key, double& value, double hi, std::string_view doc) = 0;
  virtual void Flag(std::string_view key, bool& value, std::string_view doc) = 0;
  /// One of `choices`.
  virtual void Choice(std::string_view key, std::string& value, std::span<const std::string_view> choices,
                      std::string_view doc) = 0;
  /// A list of distinct names, each one of `choices` (an empty list when `allow_empty`).
  virtual void Choices(std::string_view key, std::vector<std::string>& value, std::span<const std::string_view> choices,
                       bool allow_empty, std::string_view doc) = 0;
  /// A non-empty list of finite numbers, each in [lo, hi].
  virtual void Reals(std::string_view key, std::vector<double>& value, double lo, double hi, std::string_view doc) = 0;
  /// A non-empty list of integers, each in [lo, hi].
  virtual void Integers(std::string_view key, std::vector<int>& value, int lo, int hi, std::string_view doc) = 0;
  virtual void Counts(std::string_view key, std::vector<std::size_t>& value, std::size_t lo, std::size_t hi,
                      std::string_view doc) = 0;
};

}  // namespace underfoot::models::train
