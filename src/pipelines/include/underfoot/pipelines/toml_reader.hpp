#pragma once
/// Reading recipes (TOML), for recipe.cpp (dataset recipes) and method_recipe.cpp (method
/// recipes) alike: the one set of typed checks every value goes through, each error a RecipeError
/// naming "file:line: key", and TomlConfigReader, the ConfigVisitor that reads a block's declared
/// parameters from a recipe's tables (docs/recipes.md). Internal to the pipelines layer.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/io/names.hpp"
#include "underfoot/models/train/config_visitor.hpp"
#include "underfoot/pipelines/recipe.hpp"

namespace underfoot::pipelines::detail {

/// Parses TOML text; a syntax error is a RecipeError naming "name:line".
toml::table ParseToml(const std::string& text, const std::string& name);

/// Parsing context: the file name for messages and helpers that read typed values with checks.
class TomlReader {
 public:
  explicit TomlReader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(int line, const std::string& key, const std::string& what) const {
    throw RecipeError(fmt::format("{}:{}: {}: {}", file_, line, key, what));
  }
  [[noreturn]] void Fail(const toml::node& node, const std::string& key, const std::string& what) const {
    Fail(static_cast<int>(node.source().begin.line), key, what);
  }

  /// Every key of `t` must be one of `known`.
  void CheckKeys(const toml::table& t, const std::string& path, std::initializer_list<std::string_view> known) const {
    for (const auto& [k, v] : t) {
      if (std::find(known.begin(), known.end(), k.str()) == known.end()) {
        Fail(static_cast<int>(k.source().begin.line), Join(path, std::string(k.str())),
             fmt::format("unknown key (known here: {})", fmt::join(known, ", ")));
      }
    }
  }

  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  const toml::node* Find(const toml::table& t, std::string_view key) const { return t.get(key); }

  const toml::table& Table(const toml::table& t, std::string_view key, const std::string& path) const {
    const toml::node* n = t.get(key);
    const std::string full = Join(path, std::string(key));
    if (n == nullptr) Fail(static_cast<int>(t.source().begin.line), full, "missing table");
    if (!n->is_table()) Fail(*n, full, "must be a table");
    return *n->as_table();
  }

  std::string String(const toml::table& t, std::string_view key, const std::string& path,
                     std::optional<std::string> fallback = std::nullopt) const {
    const toml::node* n = t.get(key);
    const std::string full = Join(path, std::string(key));
    if (n == nullptr) {
      if (fallback) return *fallback;
      Fail(static_cast<int>(t.source().begin.line), full, "missing (a string)");
    }
    if (!n->is_string()) Fail(*n, full, "must be a string");
    return *n->value<std::string>();
  }

  std::string Choice(const toml::table& t, std::string_view key, const std::string& path,
                     std::initializer_list<std::string_view> choices,
                     std::optional<std::string> fallback = std::nullopt) const {
    return Choice(t, key, path, std::span<const std::string_view>(choices.begin(), choices.size()),
                  std::move(fallback));
  }
  std::string Choice(const toml::table& t, std::string_view key, const std::string& path,
                     std::span<const std::string_view> choices,
                     std::optional<std::string> fallback = std::nullopt) const {
    const toml::node* n = t.get(key);
    if (n == nullptr) return String(t, key, path, std::move(fallback));
    return ChoiceNode(*n, Join(path, std::string(key)), choices);
  }

  std::string ChoiceNode(const toml::node& n, const std::string& full,
                         std::span<const std::string_view> choices) const {
    if (!n.is_string()) Fail(n, full, "must be a string");
    std::string v = *n.value<std::string>();
    if (std::find(choices.begin(), choices.end(), v) == choices.end())
      Fail(n, full, fmt::format("\"{}\" is not one of: {}", v, fmt::join(choices, ", ")));
    return v;
  }

  double Number(const toml::table& t, std::string_view key, const std::string& path, std::optional<double> fallback,
                double lo, double hi, bool lo_open = false) const {
    const toml::node* n = t.get(key);
    const std::string full = Join(path, std::string(key));
    if (n == nullptr) {
      if (fallback) return *fallback;
      Fail(static_cast<int>(t.source().begin.line), full, "missing (a number)");
    }
    return NumberNode(*n, full, lo, hi, lo_open);
  }

  double NumberNode(const toml::node& n, const std::string& full, double lo, double hi, bool lo_open = false) const {
    double v = 0.0;
    if (n.is_integer()) {
      v = static_cast<double>(*n.value<std::int64_t>());
    } else if (n.is_floating_point()) {
      v = *n.value<double>();
    } else {
      Fail(n, full, "must be a number");
    }
    if (!std::isfinite(v) || v < lo || v > hi || (lo_open && v == lo)) {
      Fail(n, full, fmt::format("{} is out of range {}{}, {}]", v, lo_open ? "(" : "[", lo, hi));
    }
    return v;
  }

  std::int64_t Integer(const toml::table& t, std::string_view key, const std::string& path,
                       std::optional<std::int64_t> fallback, std::int64_t lo, std::int64_t hi) const {
    const toml::node* n = t.get(key);
    const std::string full = Join(path, std::string(key));
    if (n == nullptr) {
      if (fallback) return *fallback;
      Fail(static_cast<int>(t.source().begin.line), full, "missing (an integer)");
    }
    return IntegerNode(*n, full, lo, hi);
  }

  std::int64_t IntegerNode(const toml::node& n, const std::string& full, std::int64_t lo, std::int64_t hi) const {
    if (!n.is_integer()) Fail(n, full, "must be an integer");
    const auto v = *n.value<std::int64_t>();
    if (v < lo || v > hi) Fail(n, full, fmt::format("{} is out of range [{}, {}]", v, lo, hi));
    return v;
  }

  bool Bool(const toml::table& t, std::string_view key, const std::string& path, bool fallback) const {
    const toml::node* n = t.get(key);
    if (n == nullptr) return fallback;
    if (!n->is_boolean()) Fail(*n, Join(path, std::string(key)), "must be true or false");
    return *n->value<bool>();
  }

  const toml::array& Array(const toml::table& t, std::string_view key, const std::string& path) const {
    const toml::node* n = t.get(key);
    const std::string full = Join(path, std::string(key));
    if (n == nullptr) Fail(static_cast<int>(t.source().begin.line), full, "missing (an array)");
    return ArrayNode(*n, full, false);
  }

  const toml::array& ArrayNode(const toml::node& n, const std::string& full, bool allow_empty) const {
    if (!n.is_array()) Fail(n, full, "must be an array");
    if (n.as_array()->empty() && !allow_empty) Fail(n, full, "must not be empty");
    return *n.as_array();
  }

  std::vector<std::string> Strings(const toml::table& t, std::string_view key, const std::string& path) const {
    const toml::array& a = Array(t, key, path);
    std::vector<std::string> out;
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string full = fmt::format("{}[{}]", Join(path, std::string(key)), i);
      if (!a[i].is_string()) Fail(a[i], full, "must be a string");
      out.push_back(*a[i].value<std::string>());
      if (out.back().empty()) Fail(a[i], full, "must not be empty");
      if (std::count(out.begin(), out.end(), out.back()) > 1)
        Fail(a[i], full, fmt::format("\"{}\" appears twice", out.back()));
    }
    return out;
  }

  /// The one name rule (io::CheckName) for a name the recipe declares, named "file:line: key".
  void Name(int line, const std::string& key, std::string_view name, std::string_view what) const {
    try {
      io::CheckName(name, what, fmt::format("{}:{}: {}", file_, line, key));
    } catch (const io::NameError& e) {
      throw RecipeError(e.what());
    }
  }
  void Name(const toml::node& node, const std::string& key, std::string_view name, std::string_view what) const {
    Name(static_cast<int>(node.source().begin.line), key, name, what);
  }

  /// A count the recipe sizes (entries of an array, channels, features) against its bound.
  void Bound(int line, const std::string& key, std::size_t count, std::size_t bound, std::string_view what) const {
    if (count > bound)
      Fail(line, key, fmt::format("{} {}, at most {} are allowed (docs/recipes.md, Bounds)", count, what, bound));
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

/// Reads a block's declared keys from the tables of a TOML document (a recipe's root, its [quick]
/// table, or --set's lines). A declared table that is absent leaves its fields as they are; every
/// key present in a declared table must be declared.
class TomlConfigReader final : public models::train::ConfigVisitor {
 public:
  /// `prefix` names the document's tables in messages ("quick" for [quick]'s); empty for the root.
  TomlConfigReader(const toml::table& root, std::string file, std::string prefix);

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

  /// Every key of each table declared so far was declared, but for `also_allowed` keys (the
  /// document's other tables are not looked at).
  void CheckDeclaredTables(std::initializer_list<std::string_view> also_allowed = {}) const;
  /// CheckDeclaredTables, and every top-level key of the document is a declared table or one of
  /// `also_allowed`.
  void CheckNothingUnknown(std::span<const std::string_view> also_allowed) const;

 private:
  [[nodiscard]] std::string Path() const;
  [[nodiscard]] std::string KeyPath(std::string_view key) const;
  const toml::node* Get(std::string_view key);
  void CheckTable(const std::string& table, const toml::node& node,
                  std::initializer_list<std::string_view> also_allowed) const;

  const toml::table& root_;
  TomlReader r_;
  std::string prefix_;
  std::string table_name_;
  const toml::table* table_ = nullptr;
  std::set<std::string> tables_;
  std::vector<std::string> table_order_;
  std::map<std::string, std::set<std::string>> used_;
  std::map<std::string, std::vector<std::string>> declared_keys_;
};

}  // namespace underfoot::pipelines::detail
