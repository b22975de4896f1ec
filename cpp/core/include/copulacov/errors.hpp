#pragma once
/// @file
/// Errors raised for bad user input (as opposed to programming errors).

#include <stdexcept>
#include <string>

namespace copulacov {

/// Bad input: a scenario value, a parameter, a message. The message names the input, the value and why.
/// Python sees it as `copulacov.ScenarioError`, a subclass of `ValueError`.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace copulacov
