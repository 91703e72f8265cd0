#include "underfoot/models/train/xgboost_model_check.hpp"

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace underfoot::models::train {
namespace {

using nlohmann::json;

/// A recursive-descent reader of UBJSON Draft 12 (ubjson.org/type-reference): value types Z N T F
/// i U I l L d D H C S [ {, integers and floats big-endian, object keys as a length and bytes
/// without the S marker, and the optimized container forms `$type #count` and `#count`.
class UbjReader {
 public:
  UbjReader(std::span<const std::uint8_t> bytes, std::size_t max_depth) : b_(bytes), max_depth_(max_depth) {}

  json Document() {
    SkipNoOps();
    json v = Value(Marker("a value"), 0);
    if (pos_ != b_.size()) Fail(fmt::format("{} trailing byte(s) after the document", b_.size() - pos_));
    return v;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::invalid_argument(fmt::format("UBJSON byte {}: {}", pos_, what));
  }

  std::size_t Left() const { return b_.size() - pos_; }

  std::uint8_t Byte(const char* expected) {
    if (pos_ >= b_.size()) Fail(fmt::format("truncated, expected {}", expected));
    return b_[pos_++];
  }

  char Marker(const char* expected) { return static_cast<char>(Byte(expected)); }

  void SkipNoOps() {
    while (pos_ < b_.size() && b_[pos_] == 'N') ++pos_;
  }

  // n big-endian bytes as an unsigned integer.
  std::uint64_t BigEndian(std::size_t n, const char* what) {
    if (Left() < n) Fail(fmt::format("truncated {} ({} byte(s) needed, {} left)", what, n, Left()));
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) v = (v << 8) | b_[pos_++];
    return v;
  }

  std::int64_t Integer(char type) {
    switch (type) {
      case 'i':
        return static_cast<std::int8_t>(BigEndian(1, "int8"));
      case 'U':
        return static_cast<std::int64_t>(BigEndian(1, "uint8"));
      case 'I':
        return static_cast<std::int16_t>(BigEndian(2, "int16"));
      case 'l':
        return static_cast<std::int32_t>(BigEndian(4, "int32"));
      case 'L':
        return static_cast<std::int64_t>(BigEndian(8, "int64"));
      default:
        Fail(fmt::format("expected an integer marker (i U I l L), found {}", Shown(type)));
    }
  }

  static std::string Shown(char c) {
    const auto u = static_cast<unsigned char>(c);
    return u >= 0x21 && u < 0x7F ? fmt::format("'{}'", c) : fmt::format("byte 0x{:02x}", u);
  }

  // A length or count: an integer that is >= 0 and, as `unit`-byte items, fits in what is left.
  std::size_t Length(const char* what, std::size_t unit) {
    const std::int64_t n = Integer(Marker(what));
    if (n < 0) Fail(fmt::format("negative {} {}", what, n));
    if (static_cast<std::uint64_t>(n) > Left() / unit) {
      Fail(fmt::format("{} {} is beyond the end ({} byte(s) left)", what, n, Left()));
    }
    return static_cast<std::size_t>(n);
  }

  std::string Text(std::size_t n) {
    std::string s(reinterpret_cast<const char*>(b_.data() + pos_), n);
    pos_ += n;
    return s;
  }

  // The smallest number of bytes a value of this type takes after its marker (0: unknown type).
  static std::size_t MinSize(char type) {
    switch (type) {
      case 'i':
      case 'U':
      case 'C':
        return 1;
      case 'I':
        return 2;
      case 'l':
      case 'd':
        return 4;
      case 'L':
      case 'D':
        return 8;
      case 'S':
      case 'H':
        return 2;  // a length marker and its value
      case '[':
      case '{':
        return 1;  // the body of an empty container: its closing bracket
      default:
        return 0;
    }
  }

  json Value(char type, std::size_t depth) {
    switch (type) {
      case 'Z':
        return nullptr;
      case 'T':
        return true;
      case 'F':
        return false;
      case 'i':
      case 'U':
      case 'I':
      case 'l':
      case 'L':
        return Integer(type);
      case 'd': {
        const auto bits = static_cast<std::uint32_t>(BigEndian(4, "float32"));
        return static_cast<double>(std::bit_cast<float>(bits));
      }
      case 'D':
        return std::bit_cast<double>(BigEndian(8, "float64"));
      case 'C':
        return std::string(1, static_cast<char>(Byte("a char")));
      case 'S':
        return Text(Length("string length", 1));
      case 'H': {
        std::string digits = Text(Length("high-precision number length", 1));
        json v = json::parse(digits, nullptr, /*allow_exceptions=*/false);
        if (!v.is_number()) Fail("a high-precision number that is not a number");
        return v;
      }
      case '[':
      case '{': {
        if (depth >= max_depth_) Fail(fmt::format("nested deeper than {} containers", max_depth_));
        return Container(type == '{', depth + 1);
      }
      default:
        Fail(fmt::format("unknown marker {}", Shown(type)));
    }
  }

  json Container(bool object, std::size_t depth) {
    json out = object ? json::object() : json::array();
    char type = 0;
    bool counted = false;
    std::size_t count = 0;
    if (pos_ < b_.size() && b_[pos_] == '$') {
      ++pos_;
      type = Marker("a container element type");
      if (MinSize(type) == 0)
        Fail(fmt::format("container element type {} is refused (no payload, or unknown)", Shown(type)));
      if (Marker("'#' after a container type") != '#') {
        --pos_;
        Fail("expected '#' after a container type");
      }
      counted = true;
      // Each element takes at least MinSize bytes (plus a key of >= 2 bytes in an object).
      count = Length("container count", MinSize(type) + (object ? 2 : 0));
    } else if (pos_ < b_.size() && b_[pos_] == '#') {
      ++pos_;
      counted = true;
      count = Length("container count", object ? 3 : 1);
    }
    const char close = object ? '}' : ']';
    for (std::size_t i = 0;; ++i) {
      if (counted) {
        if (i == count) break;
      } else {
        SkipNoOps();
        if (pos_ < b_.size() && b_[pos_] == close) {
          ++pos_;
          break;
        }
      }
      std::string key;
      if (object) key = Text(Length("key length", 1));
      json v;
      if (type != 0) {
        v = Value(type, depth);
      } else {
        if (counted) SkipNoOps();
        v = Value(Marker(object ? "an object value" : "an array element or ']'"), depth);
      }
      if (object) {
        if (out.contains(key)) Fail(fmt::format("repeated key \"{}\"", key));
        out[key] = std::move(v);
      } else {
        out.push_back(std::move(v));
      }
    }
    return out;
  }

  std::span<const std::uint8_t> b_;
  std::size_t pos_ = 0;
  std::size_t max_depth_;
};

// ---- the model schema

// A value in a message: JSON, invalid UTF-8 replaced, cut at 60 characters.
std::string Shown(const json& v) {
  std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

[[noreturn]] void Bad(const std::string& field, const std::string& what) {
  throw std::invalid_argument(fmt::format("{}: {}", field, what));
}

const json& Member(const json& j, const std::string& field, const char* key) {
  if (!j.is_object()) Bad(field, "expected an object");
  const auto it = j.find(key);
  if (it == j.end()) Bad(field, fmt::format("missing field '{}'", key));
  return *it;
}

const json& Object(const json& j, const std::string& field, const char* key) {
  const json& v = Member(j, field, key);
  if (!v.is_object()) Bad(field + "." + key, "expected an object");
  return v;
}

const json& Array(const json& j, const std::string& field, const char* key) {
  const json& v = Member(j, field, key);
  if (!v.is_array()) Bad(field + "." + key, "expected an array");
  return v;
}

// xgboost writes its parameters as strings: a decimal integer in [lo, hi].
std::int64_t IntegerString(const json& j, const std::string& field, const char* key, std::int64_t lo, std::int64_t hi) {
  const json& v = Member(j, field, key);
  const std::string where = field + "." + key;
  if (!v.is_string()) Bad(where, "expected a decimal string");
  const std::string& s = v.get_ref<const std::string&>();
  if (s.empty() || s.size() > 18 || s.find_first_not_of("0123456789") != std::string::npos) {
    Bad(where, fmt::format("\"{}\" is not a decimal integer", s.substr(0, 40)));
  }
  const std::int64_t n = std::stoll(s);
  if (n < lo || n > hi) Bad(where, fmt::format("{} is out of range [{}, {}]", n, lo, hi));
  return n;
}

void ExpectString(const json& j, const std::string& field, const char* key, std::string_view expected) {
  const json& v = Member(j, field, key);
  if (!v.is_string() || v.get_ref<const std::string&>() != expected) {
    Bad(field + "." + key, fmt::format("expected \"{}\", found {}", expected, Shown(v)));
  }
}

// An array of exactly n integers in [lo, hi].
std::vector<std::int64_t> Integers(const json& tree, const std::string& field, const char* key, std::size_t n,
                                   std::int64_t lo, std::int64_t hi) {
  const json& a = Array(tree, field, key);
  const std::string where = field + "." + key;
  if (a.size() != n) Bad(where, fmt::format("has {} entries, num_nodes is {}", a.size(), n));
  std::vector<std::int64_t> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!a[i].is_number_integer()) Bad(fmt::format("{}[{}]", where, i), "expected an integer");
    const auto v = a[i].get<std::int64_t>();
    if (v < lo || v > hi) Bad(fmt::format("{}[{}]", where, i), fmt::format("{} is out of range [{}, {}]", v, lo, hi));
    out[i] = v;
  }
  return out;
}

// An array of exactly n numbers; finite ones unless `any` (loss_changes and sum_hessian may be anything).
void Numbers(const json& tree, const std::string& field, const char* key, std::size_t n, bool finite) {
  const json& a = Array(tree, field, key);
  const std::string where = field + "." + key;
  if (a.size() != n) Bad(where, fmt::format("has {} entries, num_nodes is {}", a.size(), n));
  for (std::size_t i = 0; i < n; ++i) {
    if (!a[i].is_number()) Bad(fmt::format("{}[{}]", where, i), "expected a number");
    if (finite && !std::isfinite(a[i].get<double>())) Bad(fmt::format("{}[{}]", where, i), "not a finite number");
  }
}

void CheckTree(const json& tree, const std::string& field, std::size_t index, std::int64_t num_feature) {
  if (!tree.is_object()) Bad(field, "expected an object");
  const json& id = Member(tree, field, "id");
  if (!id.is_number_integer() || id.get<std::int64_t>() != static_cast<std::int64_t>(index)) {
    Bad(field + ".id", fmt::format("expected {}, found {}", index, Shown(id)));
  }
  const json& param = Object(tree, field, "tree_param");
  const std::string pfield = field + ".tree_param";
  constexpr std::int64_t kMaxNodes = std::numeric_limits<std::int32_t>::max() / 2;
  const auto n = static_cast<std::size_t>(IntegerString(param, pfield, "num_nodes", 1, kMaxNodes));
  const auto deleted =
      static_cast<std::size_t>(IntegerString(param, pfield, "num_deleted", 0, static_cast<std::int64_t>(n) - 1));
  if (IntegerString(param, pfield, "num_feature", 1, num_feature) != num_feature) {
    Bad(pfield + ".num_feature", fmt::format("differs from learner_model_param.num_feature = {}", num_feature));
  }
  IntegerString(param, pfield, "size_leaf_vector", 0, 0);

  const auto last = static_cast<std::int64_t>(n) - 1;
  const auto left = Integers(tree, field, "left_children", n, -1, last);
  const auto right = Integers(tree, field, "right_children", n, -1, last);
  const auto parents = Integers(tree, field, "parents", n, -1, std::numeric_limits<std::int32_t>::max());
  const auto split = Integers(tree, field, "split_indices", n, 0, std::numeric_limits<std::uint32_t>::max() >> 1);
  Integers(tree, field, "default_left", n, 0, 1);
  Integers(tree, field, "split_type", n, 0, 0);  // 0 numerical; this library trains no categorical splits
  Numbers(tree, field, "split_conditions", n, true);
  Numbers(tree, field, "base_weights", n, true);
  Numbers(tree, field, "loss_changes", n, false);
  Numbers(tree, field, "sum_hessian", n, false);
  for (const char* key : {"categories", "categories_nodes", "categories_segments", "categories_sizes"}) {
    if (!Array(tree, field, key).empty()) Bad(field + "." + key, "expected empty (no categorical splits)");
  }
  // The nodes reachable from the root form a tree: each reached once, from the parent it names.
  std::vector<char> seen(n, 0);
  std::vector<std::size_t> todo{0};
  seen[0] = 1;
  std::size_t reached = 0;
  while (!todo.empty()) {
    const std::size_t i = todo.back();
    todo.pop_back();
    ++reached;
    if ((left[i] < 0) != (right[i] < 0)) {
      Bad(fmt::format("{}.left_children[{}]", field, i),
          fmt::format("node {} has one child ({}, {}), expected two or none", i, left[i], right[i]));
    }
    if (left[i] < 0) continue;
    if (split[i] >= num_feature) {
      Bad(fmt::format("{}.split_indices[{}]", field, i),
          fmt::format("feature {} of a model with {} features", split[i], num_feature));
    }
    for (const std::int64_t c : {left[i], right[i]}) {
      const auto ci = static_cast<std::size_t>(c);
      if (seen[ci] != 0)
        Bad(fmt::format("{}.left_children[{}]", field, i),
            fmt::format("node {} is reached twice (a cycle or a shared node)", c));
      if (parents[ci] != static_cast<std::int64_t>(i)) {
        Bad(fmt::format("{}.parents[{}]", field, ci),
            fmt::format("node {} is a child of {}, its parent field says {}", c, i, parents[ci]));
      }
      seen[ci] = 1;
      todo.push_back(ci);
    }
  }
  if (reached + deleted != n) {
    Bad(field, fmt::format("{} of {} nodes are reachable from the root, {} are marked deleted", reached, n, deleted));
  }
}

}  // namespace

nlohmann::json ReadUbjson(std::span<const std::uint8_t> bytes, std::size_t max_depth) {
  return UbjReader(bytes, max_depth).Document();
}

void CheckXgboostModel(const nlohmann::json& model, std::size_t num_outputs) {
  if (num_outputs < 2) throw std::invalid_argument("xgboost model check: num_outputs must be >= 2");
  const auto k = static_cast<std::int64_t>(num_outputs);
  const json& version = Array(model, "model", "version");
  if (version.size() != 3 || !version[0].is_number_integer() || version[0].get<std::int64_t>() != 1) {
    Bad("version", fmt::format("expected [1, minor, patch], found {}", Shown(version)));
  }
  const json& learner = Object(model, "model", "learner");
  const json& lparam = Object(learner, "learner", "learner_model_param");
  const std::string lp = "learner.learner_model_param";
  if (IntegerString(lparam, lp, "num_class", 0, 1 << 20) != k)
    Bad(lp + ".num_class", fmt::format("expected {} (the trained classes)", k));
  const std::int64_t num_feature =
      IntegerString(lparam, lp, "num_feature", 1, std::numeric_limits<std::int32_t>::max());
  IntegerString(lparam, lp, "num_target", 1, 1);
  const json& objective = Object(learner, "learner", "objective");
  ExpectString(objective, "learner.objective", "name", "multi:softprob");
  if (IntegerString(Object(objective, "learner.objective", "softmax_multiclass_param"),
                    "learner.objective.softmax_multiclass_param", "num_class", 0, 1 << 20) != k) {
    Bad("learner.objective.softmax_multiclass_param.num_class", fmt::format("expected {}", k));
  }
  for (const auto& [key, value] : Object(learner, "learner", "attributes").items()) {
    if (!value.is_string()) Bad(fmt::format("learner.attributes.{}", key.substr(0, 40)), "expected a string");
  }
  for (const char* key : {"feature_names", "feature_types"}) {
    if (!Array(learner, "learner", key).empty()) Bad(fmt::format("learner.{}", key), "expected empty");
  }
  const json& booster = Object(learner, "learner", "gradient_booster");
  ExpectString(booster, "learner.gradient_booster", "name", "gbtree");
  const std::string mf = "learner.gradient_booster.model";
  const json& gbtree = Object(booster, "learner.gradient_booster", "model");
  const json& gparam = Object(gbtree, mf, "gbtree_model_param");
  IntegerString(gparam, mf + ".gbtree_model_param", "num_parallel_tree", 1, 1);
  const std::int64_t num_trees = IntegerString(gparam, mf + ".gbtree_model_param", "num_trees", 1, 1 << 24);
  const json& trees = Array(gbtree, mf, "trees");
  const json& info = Array(gbtree, mf, "tree_info");
  if (static_cast<std::int64_t>(trees.size()) != num_trees || info.size() != trees.size()) {
    Bad(mf, fmt::format("{} trees and {} tree_info entries, num_trees says {}", trees.size(), info.size(), num_trees));
  }
  for (std::size_t t = 0; t < info.size(); ++t) {
    if (!info[t].is_number_integer() || info[t].get<std::int64_t>() < 0 || info[t].get<std::int64_t>() >= k) {
      Bad(fmt::format("{}.tree_info[{}]", mf, t),
          fmt::format("expected an output in 0..{}, found {}", k - 1, Shown(info[t])));
    }
    CheckTree(trees[t], fmt::format("{}.trees[{}]", mf, t), t, num_feature);
  }
}

}  // namespace underfoot::models::train
