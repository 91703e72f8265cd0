#pragma once
/// Derived-channel expressions of a recipe (docs/recipes.md): numbers, channel names, + - * /,
/// unary minus, parentheses, abs(x), sqrt(x), min(a, b), max(a, b). An expression is compiled once
/// into a postfix program over channel indices and evaluated over whole sample arrays.
#include <cstddef>
#include <functional>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace underfoot::pipelines {

/// A syntax error or an unknown name; `column` is the 1-based character position in the text.
class ExpressionError : public std::runtime_error {
 public:
  ExpressionError(const std::string& message, std::size_t column) : std::runtime_error(message), column_(column) {}
  [[nodiscard]] std::size_t column() const { return column_; }

 private:
  std::size_t column_;
};

class Expression {
 public:
  /// Maps a channel name to its index, or nullopt for an unknown name.
  using Resolver = std::function<std::optional<std::size_t>(std::string_view)>;

  /// Compiles `text`; throws ExpressionError naming the column of the problem.
  static Expression Compile(std::string_view text, const Resolver& resolve);

  /// The channel indices the expression reads (each once, ascending).
  [[nodiscard]] const std::vector<std::size_t>& inputs() const { return inputs_; }

  /// out[i] = expression over channels[c][i], for i < out.size(); every channel span must be at least
  /// out.size() long. IEEE semantics: a division by zero gives an infinity, which the caller checks.
  void Evaluate(std::span<const std::span<const double>> channels, std::span<double> out) const;

  /// The value for one sample (channels given by value, indexed like the resolver's indices).
  [[nodiscard]] double EvaluateOne(std::span<const double> values) const;

  enum class Op : unsigned char { kConst, kChannel, kNeg, kAdd, kSub, kMul, kDiv, kAbs, kSqrt, kMin, kMax };
  /// One postfix instruction: a constant, a channel, or an operator on the top of the stack.
  struct Instr {
    Op op;
    double value;
    std::size_t channel;
  };
  /// The compiled program (what `underfoot export` writes for the microcontroller) and the deepest
  /// stack it needs.
  [[nodiscard]] const std::vector<Instr>& program() const { return program_; }
  [[nodiscard]] std::size_t max_depth() const { return max_depth_; }

 private:
  friend class ExpressionParser;
  std::vector<Instr> program_;
  std::vector<std::size_t> inputs_;
  std::size_t max_depth_ = 0;
};

}  // namespace underfoot::pipelines
