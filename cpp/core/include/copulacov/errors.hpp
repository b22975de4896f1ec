#pragma once
/// @file
/// The two kinds of error: bad user input (InputError), and a broken contract between parts of the program
/// (ContractViolation, raised by COPULACOV_DEMAND), which is a programming error and never a user's mistake.

#include <stdexcept>
#include <string>

namespace copulacov {

/// Bad input: a scenario value, a parameter, a message. The message names the input, the value and why.
/// Python sees it as `copulacov.ScenarioError`, a subclass of `ValueError`.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A caller broke a function's precondition (a vector of the wrong length, an index out of range): a bug in
/// the caller, which COPULACOV_DEMAND reports with the condition and where it was checked. Python sees it as
/// a RuntimeError.
class ContractViolation : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace detail {
/// Throws the ContractViolation of a failed COPULACOV_DEMAND (out of line and cold).
[[noreturn]] __attribute__((cold)) void contract_violated(const char* condition, const char* function, const char* file,
                                                          int line, const std::string& what);
}  // namespace detail

}  // namespace copulacov

/// Checks a precondition at a module boundary (once per call, never in a per-cell loop) and throws
/// copulacov::ContractViolation naming `what` (a string expression, evaluated only when the check fails), the
/// condition and its place when it does not hold. Bad user input is not a contract violation: it gets an
/// InputError with a message for the user. The failing branch is a lambda of its own, not inlined and cold, so
/// the message's code stays out of the checked function: a check costs it a comparison and a branch (in place,
/// the message's code would make the twenty-robot bench execute 1.5 % more instructions).
#define COPULACOV_DEMAND(condition, what)                                                                             \
  do {                                                                                                                \
    if (!(condition)) {                                                                                               \
      const char* const copulacov_demanding_function = __func__;                                                      \
      [&]() __attribute__((noinline, cold)) {                                                                         \
        ::copulacov::detail::contract_violated(#condition, copulacov_demanding_function, __FILE__, __LINE__, (what)); \
      }();                                                                                                            \
    }                                                                                                                 \
  } while (false)
