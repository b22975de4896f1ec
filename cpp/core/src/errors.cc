#include "copulacov/errors.hpp"

namespace copulacov::detail {

void contract_violated(const char* condition, const char* function, const char* file, int line,
                       const std::string& what) {
  throw ContractViolation(std::string(function) + ": " + what + " (" + condition + " failed at " + file + ":" +
                          std::to_string(line) + ")");
}

}  // namespace copulacov::detail
