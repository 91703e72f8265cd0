#pragma once
/// A block's parameters, declared once (models/train/config_visitor.hpp): the study gate and the
/// key list of the docs (`underfoot recipes --keys NAME`).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "underfoot/models/train/config_visitor.hpp"

namespace underfoot::pipelines {

using models::train::ConfigVisitor;

/// Whether the study block `name` runs, when `selected` lists the blocks to run (empty = all).
inline bool RunsStudy(const std::vector<std::string>& selected, std::string_view name) {
  if (selected.empty()) return true;
  for (const auto& s : selected)
    if (s == name) return true;
  return false;
}

/// One key a Describe function declares, as documented (KeysOf).
struct ConfigKey {
  std::string table, key, kind, range, value, doc;
};

/// Lists the keys a Describe declares, with their current values, in declaration order.
class KeyLister final : public ConfigVisitor {
 public:
  /// Every key `block.Describe` declares (a table's own entry has an empty key).
  template <class Block>
  static std::vector<ConfigKey> Of(Block& block) {
    KeyLister lister;
    block.Describe(lister);
    return std::move(lister.keys);
  }

  void Table(std::string_view name, std::string_view doc) override;
  void Count(std::string_view key, std::size_t& value, std::size_t lo, std::size_t hi, std::string_view doc) override;
  void Integer(std::string_view key, int& value, int lo, int hi, std::string_view doc) override;
  void Seed(std::string_view key, std::uint64_t& value, std::string_view doc) override;
  void Real(std::string_view key, double& value, double lo, double hi, std::string_view doc) override;
  void Positive(std::string_view key, double& value, double hi, std::string_view doc) override;
  void Flag(std::string_view key, bool& value, std::string_view doc) override;
  void Choice(std::string_view key, std::string& value, std::span<const std::string_view> choices,
              std::string_view doc) override;
  void Choices(std::string_view key, std::vector<std::string>& value, std::span<const std::string_view> choices,
               bool allow_empty, std::string_view doc) override;
  void Reals(std::string_view key, std::vector<double>& value, double lo, double hi, std::string_view doc) override;
  void Integers(std::string_view key, std::vector<int>& value, int lo, int hi, std::string_view doc) override;
  void Counts(std::string_view key, std::vector<std::size_t>& value, std::size_t lo, std::size_t hi,
              std::string_view doc) override;

  std::vector<ConfigKey> keys;

 private:
  void Add(std::string_view key, std::string kind, std::string range, std::string value, std::string_view doc);
  std::string table_;
};

}  // namespace underfoot::pipelines
