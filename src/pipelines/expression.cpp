#include "underfoot/pipelines/expression.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

namespace underfoot::pipelines {

/// Recursive-descent parser: expr := term (('+'|'-') term)*, term := unary (('*'|'/') unary)*,
/// unary := '-' unary | primary, primary := number | name | name '(' expr (',' expr)? ')' | '(' expr ')'.
class ExpressionParser {
 public:
  ExpressionParser(std::string_view text, const Expression::Resolver& resolve) : text_(text), resolve_(resolve) {}

  Expression Parse() {
    ParseExpr();
    SkipSpace();
    if (pos_ != text_.size()) Fail(fmt::format("unexpected '{}'", text_[pos_]));
    if (out_.program_.empty()) Fail("empty expression");
    std::sort(out_.inputs_.begin(), out_.inputs_.end());
    out_.inputs_.erase(std::unique(out_.inputs_.begin(), out_.inputs_.end()), out_.inputs_.end());
    return std::move(out_);
  }

 private:
  using Op = Expression::Op;

  [[noreturn]] void Fail(const std::string& what) const { throw ExpressionError(what, pos_ + 1); }
  void SkipSpace() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_])) != 0) ++pos_;
  }
  bool Accept(char c) {
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  void Expect(char c) {
    if (!Accept(c))
      Fail(pos_ < text_.size() ? fmt::format("expected '{}' but found '{}'", c, text_[pos_])
                               : fmt::format("expected '{}' at the end", c));
  }
  void Emit(Op op, int stack_change, double value = 0.0, std::size_t channel = 0) {
    out_.program_.push_back({op, value, channel});
    depth_ += stack_change;
    out_.max_depth_ = std::max(out_.max_depth_, static_cast<std::size_t>(depth_));
  }

  void ParseExpr() {
    ParseTerm();
    for (;;) {
      if (Accept('+')) {
        ParseTerm();
        Emit(Op::kAdd, -1);
      } else if (Accept('-')) {
        ParseTerm();
        Emit(Op::kSub, -1);
      } else {
        return;
      }
    }
  }
  void ParseTerm() {
    ParseUnary();
    for (;;) {
      if (Accept('*')) {
        ParseUnary();
        Emit(Op::kMul, -1);
      } else if (Accept('/')) {
        ParseUnary();
        Emit(Op::kDiv, -1);
      } else {
        return;
      }
    }
  }
  // Every level of nesting (parentheses, a function's arguments, a unary minus) passes here: the
  // limit keeps the recursion far from the end of the stack on any input.
  void ParseUnary() {
    if (++nesting_ > kMaxNesting) Fail(fmt::format("nested more than {} levels deep", kMaxNesting));
    if (Accept('-')) {
      ParseUnary();
      Emit(Op::kNeg, 0);
    } else {
      ParsePrimary();
    }
    --nesting_;
  }
  void ParsePrimary() {
    SkipSpace();
    if (pos_ >= text_.size()) Fail("expected a number, a channel or '(' at the end");
    const char c = text_[pos_];
    if (Accept('(')) {
      ParseExpr();
      Expect(')');
      return;
    }
    if (std::isdigit(static_cast<unsigned char>(c)) != 0 || c == '.') {
      double v = 0.0;
      const auto* first = text_.data() + pos_;
      const auto [ptr, ec] = std::from_chars(first, text_.data() + text_.size(), v);
      if (ec != std::errc() || !std::isfinite(v)) Fail("malformed number");
      pos_ += static_cast<std::size_t>(ptr - first);
      Emit(Op::kConst, 1, v);
      return;
    }
    if (std::isalpha(static_cast<unsigned char>(c)) != 0 || c == '_') {
      const std::size_t start = pos_;
      while (pos_ < text_.size() &&
             (std::isalnum(static_cast<unsigned char>(text_[pos_])) != 0 || text_[pos_] == '_')) {
        ++pos_;
      }
      const std::string_view name = text_.substr(start, pos_ - start);
      if (Accept('(')) {
        ParseFunction(name, start);
        return;
      }
      const auto index = resolve_(name);
      if (!index) {
        pos_ = start;
        Fail(fmt::format("unknown channel '{}'", name));
      }
      out_.inputs_.push_back(*index);
      Emit(Op::kChannel, 1, 0.0, *index);
      return;
    }
    Fail(fmt::format("unexpected '{}'", c));
  }
  void ParseFunction(std::string_view name, std::size_t start) {
    int arity = 0;
    Op op{};
    if (name == "abs") {
      arity = 1, op = Op::kAbs;
    } else if (name == "sqrt") {
      arity = 1, op = Op::kSqrt;
    } else if (name == "min") {
      arity = 2, op = Op::kMin;
    } else if (name == "max") {
      arity = 2, op = Op::kMax;
    } else {
      pos_ = start;
      Fail(fmt::format("unknown function '{}' (known: abs, sqrt, min, max)", name));
    }
    ParseExpr();
    for (int i = 1; i < arity; ++i) {
      Expect(',');
      ParseExpr();
    }
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == ',')
      Fail(fmt::format("{}() takes {} argument{}", name, arity, arity > 1 ? "s" : ""));
    Expect(')');
    Emit(op, 1 - arity);
  }

  std::string_view text_;
  const Expression::Resolver& resolve_;
  static constexpr int kMaxNesting = 64;
  std::size_t pos_ = 0;
  int depth_ = 0;
  int nesting_ = 0;
  Expression out_;
};

Expression Expression::Compile(std::string_view text, const Resolver& resolve) {
  return ExpressionParser(text, resolve).Parse();
}

namespace {
using Op = Expression::Op;
inline double Apply(Op op, double a, double b) {
  switch (op) {
    case Op::kAdd:
      return a + b;
    case Op::kSub:
      return a - b;
    case Op::kMul:
      return a * b;
    case Op::kDiv:
      return a / b;
    case Op::kMin:
      return std::fmin(a, b);
    case Op::kMax:
      return std::fmax(a, b);
    default:
      return 0.0;
  }
}
}  // namespace

void Expression::Evaluate(std::span<const std::span<const double>> channels, std::span<double> out) const {
  // One stack of arrays, block by block: each instruction is a tight loop over a block's samples,
  // and the stack holds max_depth_ x kBlock values whatever the run's length (docs/recipes.md, Bounds).
  constexpr std::size_t kBlock = 4096;
  const std::size_t total = out.size();
  std::vector<std::vector<double>> stack(max_depth_, std::vector<double>(std::min(total, kBlock)));
  for (std::size_t from = 0; from < total; from += kBlock) {
    const std::size_t n = std::min(kBlock, total - from);
    std::size_t top = 0;
    for (const Instr& in : program_) {
      switch (in.op) {
        case Op::kConst:
          std::fill_n(stack[top].begin(), n, in.value), ++top;
          break;
        case Op::kChannel:
          std::copy_n(channels[in.channel].begin() + static_cast<std::ptrdiff_t>(from), n, stack[top].begin()), ++top;
          break;
        case Op::kNeg:
          for (std::size_t i = 0; i < n; ++i) stack[top - 1][i] = -stack[top - 1][i];
          break;
        case Op::kAbs:
          for (std::size_t i = 0; i < n; ++i) stack[top - 1][i] = std::fabs(stack[top - 1][i]);
          break;
        case Op::kSqrt:
          for (std::size_t i = 0; i < n; ++i) stack[top - 1][i] = std::sqrt(stack[top - 1][i]);
          break;
        default: {
          auto& a = stack[top - 2];
          const auto& b = stack[top - 1];
          for (std::size_t i = 0; i < n; ++i) a[i] = Apply(in.op, a[i], b[i]);
          --top;
        }
      }
    }
    std::copy_n(stack[0].begin(), n, out.begin() + static_cast<std::ptrdiff_t>(from));
  }
}

double Expression::EvaluateOne(std::span<const double> values) const {
  std::vector<double> stack(max_depth_);
  std::size_t top = 0;
  for (const Instr& in : program_) {
    switch (in.op) {
      case Op::kConst:
        stack[top++] = in.value;
        break;
      case Op::kChannel:
        stack[top++] = values[in.channel];
        break;
      case Op::kNeg:
        stack[top - 1] = -stack[top - 1];
        break;
      case Op::kAbs:
        stack[top - 1] = std::fabs(stack[top - 1]);
        break;
      case Op::kSqrt:
        stack[top - 1] = std::sqrt(stack[top - 1]);
        break;
      default:
        stack[top - 2] = Apply(in.op, stack[top - 2], stack[top - 1]);
        --top;
    }
  }
  return stack[0];
}

}  // namespace underfoot::pipelines
