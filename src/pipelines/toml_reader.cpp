#include "underfoot/pipelines/toml_reader.hpp"

#include <limits>

namespace underfoot::pipelines::detail {

toml::table ParseToml(const std::string& text, const std::string& name) {
  try {
    return toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    throw RecipeError(fmt::format("{}:{}: TOML syntax: {}", name, e.source().begin.line, e.description()));
  }
}

TomlConfigReader::TomlConfigReader(const toml::table& root, std::string file, std::string prefix)
    : root_(root), r_(std::move(file)), prefix_(std::move(prefix)) {}

std::string TomlConfigReader::Path() const { return TomlReader::Join(prefix_, table_name_); }
std::string TomlConfigReader::KeyPath(std::string_view key) const { return TomlReader::Join(Path(), std::string(key)); }

const toml::node* TomlConfigReader::Get(std::string_view key) {
  if (std::find(table_order_.begin(), table_order_.end(), table_name_) == table_order_.end())
    table_order_.push_back(table_name_);
  used_[table_name_].insert(std::string(key));
  declared_keys_[table_name_].emplace_back(key);
  return table_ != nullptr ? table_->get(key) : nullptr;
}

void TomlConfigReader::Table(std::string_view name, std::string_view /*doc*/) {
  table_name_ = std::string(name);
  tables_.insert(table_name_);
  table_ = nullptr;
  if (const toml::node* n = root_.get(name)) {
    if (!n->is_table()) r_.Fail(*n, Path(), "must be a table");
    table_ = n->as_table();
  }
}

void TomlConfigReader::Count(std::string_view key, std::size_t& value, std::size_t lo, std::size_t hi,
                             std::string_view /*doc*/) {
  constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  if (const toml::node* n = Get(key)) {
    value = static_cast<std::size_t>(r_.IntegerNode(*n, KeyPath(key), static_cast<std::int64_t>(lo),
                                                    static_cast<std::int64_t>(std::min<std::uint64_t>(hi, kMax))));
  }
}
void TomlConfigReader::Integer(std::string_view key, int& value, int lo, int hi, std::string_view /*doc*/) {
  if (const toml::node* n = Get(key)) value = static_cast<int>(r_.IntegerNode(*n, KeyPath(key), lo, hi));
}
void TomlConfigReader::Seed(std::string_view key, std::uint64_t& value, std::string_view /*doc*/) {
  if (const toml::node* n = Get(key))
    value = static_cast<std::uint64_t>(r_.IntegerNode(*n, KeyPath(key), 0, std::numeric_limits<std::int64_t>::max()));
}
void TomlConfigReader::Real(std::string_view key, double& value, double lo, double hi, std::string_view /*doc*/) {
  if (const toml::node* n = Get(key)) value = r_.NumberNode(*n, KeyPath(key), lo, hi);
}
void TomlConfigReader::Positive(std::string_view key, double& value, double hi, std::string_view /*doc*/) {
  if (const toml::node* n = Get(key)) value = r_.NumberNode(*n, KeyPath(key), 0.0, hi, true);
}
void TomlConfigReader::Flag(std::string_view key, bool& value, std::string_view /*doc*/) {
  if (const toml::node* n = Get(key)) {
    if (!n->is_boolean()) r_.Fail(*n, KeyPath(key), "must be true or false");
    value = *n->value<bool>();
  }
}
void TomlConfigReader::Choice(std::string_view key, std::string& value, std::span<const std::string_view> choices,
                              std::string_view /*doc*/) {
  if (const toml::node* n = Get(key)) value = r_.ChoiceNode(*n, KeyPath(key), choices);
}
void TomlConfigReader::Choices(std::string_view key, std::vector<std::string>& value,
                               std::span<const std::string_view> choices, bool allow_empty, std::string_view /*doc*/) {
  const toml::node* n = Get(key);
  if (n == nullptr) return;
  const auto& a = r_.ArrayNode(*n, KeyPath(key), allow_empty);
  std::vector<std::string> out;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string path = fmt::format("{}[{}]", KeyPath(key), i);
    std::string v = r_.ChoiceNode(*a.get(i), path, choices);
    if (std::find(out.begin(), out.end(), v) != out.end())
      r_.Fail(*a.get(i), path, fmt::format("\"{}\" is listed twice", v));
    out.push_back(std::move(v));
  }
  value = std::move(out);
}
void TomlConfigReader::Reals(std::string_view key, std::vector<double>& value, double lo, double hi,
                             std::string_view /*doc*/) {
  const toml::node* n = Get(key);
  if (n == nullptr) return;
  const auto& a = r_.ArrayNode(*n, KeyPath(key), false);
  std::vector<double> out;
  for (std::size_t i = 0; i < a.size(); ++i)
    out.push_back(r_.NumberNode(*a.get(i), fmt::format("{}[{}]", KeyPath(key), i), lo, hi));
  value = std::move(out);
}
void TomlConfigReader::Integers(std::string_view key, std::vector<int>& value, int lo, int hi,
                                std::string_view /*doc*/) {
  const toml::node* n = Get(key);
  if (n == nullptr) return;
  const auto& a = r_.ArrayNode(*n, KeyPath(key), false);
  std::vector<int> out;
  for (std::size_t i = 0; i < a.size(); ++i)
    out.push_back(static_cast<int>(r_.IntegerNode(*a.get(i), fmt::format("{}[{}]", KeyPath(key), i), lo, hi)));
  value = std::move(out);
}
void TomlConfigReader::Counts(std::string_view key, std::vector<std::size_t>& value, std::size_t lo, std::size_t hi,
                              std::string_view /*doc*/) {
  const toml::node* n = Get(key);
  if (n == nullptr) return;
  const auto& a = r_.ArrayNode(*n, KeyPath(key), false);
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < a.size(); ++i) {
    out.push_back(
        static_cast<std::size_t>(r_.IntegerNode(*a.get(i), fmt::format("{}[{}]", KeyPath(key), i),
                                                static_cast<std::int64_t>(lo), static_cast<std::int64_t>(hi))));
  }
  value = std::move(out);
}

void TomlConfigReader::CheckTable(const std::string& table, const toml::node& node,
                                  std::initializer_list<std::string_view> also_allowed) const {
  if (!node.is_table()) return;  // reported by Table()
  static const std::set<std::string> kNone;
  const auto& declared = used_.count(table) != 0 ? used_.at(table) : kNone;
  for (const auto& [k, v] : *node.as_table()) {
    const std::string key(k.str());
    if (declared.count(key) != 0 || std::find(also_allowed.begin(), also_allowed.end(), key) != also_allowed.end())
      continue;
    std::vector<std::string> listed(also_allowed.begin(), also_allowed.end());
    if (declared_keys_.count(table) != 0)
      listed.insert(listed.end(), declared_keys_.at(table).begin(), declared_keys_.at(table).end());
    r_.Fail(static_cast<int>(k.source().begin.line), TomlReader::Join(TomlReader::Join(prefix_, table), key),
            fmt::format("unknown key (known here: {})", fmt::join(listed, ", ")));
  }
}

void TomlConfigReader::CheckDeclaredTables(std::initializer_list<std::string_view> also_allowed) const {
  for (const auto& table : tables_) {
    if (const toml::node* node = root_.get(table)) CheckTable(table, *node, also_allowed);
  }
}

void TomlConfigReader::CheckNothingUnknown(std::span<const std::string_view> also_allowed) const {
  for (const auto& [k, v] : root_) {
    const std::string key(k.str());
    if (tables_.count(key) != 0) {
      CheckTable(key, v, {});
    } else if (std::find(also_allowed.begin(), also_allowed.end(), key) == also_allowed.end()) {
      std::vector<std::string> known(also_allowed.begin(), also_allowed.end());
      known.insert(known.end(), table_order_.begin(), table_order_.end());
      r_.Fail(static_cast<int>(k.source().begin.line), TomlReader::Join(prefix_, key),
              fmt::format("unknown key (known here: {})", fmt::join(known, ", ")));
    }
  }
}

}  // namespace underfoot::pipelines::detail
