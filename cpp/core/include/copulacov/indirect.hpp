#pragma once
/// @file
/// Indirect<T>: a value of type T kept on the heap, copied and moved as a value (as C++26's std::indirect). A
/// public header can then hold a member whose type it only declares, such as the internal map types of the
/// simulator, a robot agent and the testbed: only the owner's source file, where T is complete, copies, moves or
/// destroys one, through the owner's special members defined there.

#include <memory>
#include <utility>

namespace copulacov {

template <class T>
class Indirect {
 public:
  /// A T made from `args`.
  template <class... Args>
  static Indirect make(Args&&... args) {
    Indirect value;
    value.p_ = std::make_unique<T>(std::forward<Args>(args)...);
    return value;
  }
  Indirect() = default;  // empty: only a moved-from or unassigned value is, and it is never read
  Indirect(const Indirect& other) : p_(other.p_ ? std::make_unique<T>(*other.p_) : nullptr) {}
  Indirect(Indirect&&) noexcept = default;
  Indirect& operator=(const Indirect& other) {
    if (this != &other) p_ = other.p_ ? std::make_unique<T>(*other.p_) : nullptr;
    return *this;
  }
  Indirect& operator=(Indirect&&) noexcept = default;
  ~Indirect() = default;

  T& operator*() { return *p_; }
  const T& operator*() const { return *p_; }
  T* operator->() { return p_.get(); }
  const T* operator->() const { return p_.get(); }

 private:
  std::unique_ptr<T> p_;
};

}  // namespace copulacov
