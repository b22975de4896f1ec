#include "copulacov/copula.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "copulacov/errors.hpp"

namespace copulacov {
namespace {

std::string format_number(double x) {
  std::ostringstream os;
  os.precision(12);
  os << x;
  return os.str();
}

// Frank (15). With c = 1 − e^{−δ}: ψ(w) = (1 − e^{−δw})/c, ψ⁻¹(z) = −ln(1 − z c)/δ.
class FrankGenerator final : public ArchimedeanGenerator {
 public:
  explicit FrankGenerator(double delta) : delta_(delta), c_(-std::expm1(-delta)) {}
  double psi(double w) const override { return -std::expm1(-delta_ * w) / c_; }
  double psi_derivative(double w) const override { return delta_ * std::exp(-delta_ * w) / c_; }
  double psi_inverse(double z) const override { return -std::log1p(-z * c_) / delta_; }
  double psi_inverse_derivative(double z) const override { return c_ / (delta_ * (1.0 - z * c_)); }
  double psi_inverse_difference(double z1, double z0) const override {
    // −(1/δ)·ln((1 − z1 c)/(1 − z0 c)) written with log1p of the small relative change.
    return -std::log1p((z0 - z1) * c_ / (1.0 - z0 * c_)) / delta_;
  }
  std::string family() const override { return "frank"; }
  double parameter() const override { return delta_; }

 private:
  double delta_;
  double c_;
};

// Clayton in multiplicative form: ψ = exp(−φ) with additive generator φ(w) = (w^{−θ} − 1)/θ.
class ClaytonGenerator final : public ArchimedeanGenerator {
 public:
  explicit ClaytonGenerator(double theta) : theta_(theta) {}
  double psi(double w) const override {
    if (w <= 0.0) return 0.0;
    return std::exp(-(std::pow(w, -theta_) - 1.0) / theta_);
  }
  double psi_derivative(double w) const override {
    if (w <= 0.0) return 0.0;
    return psi(w) * std::pow(w, -theta_ - 1.0);
  }
  double psi_inverse(double z) const override {
    if (z <= 0.0) return 0.0;
    return std::pow(1.0 - theta_ * std::log(z), -1.0 / theta_);
  }
  double psi_inverse_derivative(double z) const override {
    if (z <= 0.0) return 0.0;
    return std::pow(1.0 - theta_ * std::log(z), -1.0 / theta_ - 1.0) / z;
  }
  std::string family() const override { return "clayton"; }
  double parameter() const override { return theta_; }

 private:
  double theta_;
};

// Gumbel–Hougaard: ψ(w) = exp(−(−ln w)^θ).
class GumbelGenerator final : public ArchimedeanGenerator {
 public:
  explicit GumbelGenerator(double theta) : theta_(theta) {}
  double psi(double w) const override {
    if (w <= 0.0) return 0.0;
    return std::exp(-std::pow(-std::log(w), theta_));
  }
  double psi_derivative(double w) const override {
    if (w <= 0.0) return 0.0;
    if (w >= 1.0) return theta_ == 1.0 ? 1.0 : 0.0;  // limit of θ(−ln w)^{θ−1}/w at w = 1
    return psi(w) * theta_ * std::pow(-std::log(w), theta_ - 1.0) / w;
  }
  double psi_inverse(double z) const override {
    if (z <= 0.0) return 0.0;
    return std::exp(-std::pow(-std::log(z), 1.0 / theta_));
  }
  double psi_inverse_derivative(double z) const override {
    if (z <= 0.0) return 0.0;
    if (z >= 1.0) return theta_ == 1.0 ? 1.0 : std::numeric_limits<double>::infinity();
    return psi_inverse(z) * std::pow(-std::log(z), 1.0 / theta_ - 1.0) / (theta_ * z);
  }
  std::string family() const override { return "gumbel"; }
  double parameter() const override { return theta_; }

 private:
  double theta_;
};

// Ali–Mikhail–Haq: ψ(w) = w / (1 − θ(1 − w)).
class AmhGenerator final : public ArchimedeanGenerator {
 public:
  explicit AmhGenerator(double theta) : theta_(theta) {}
  double psi(double w) const override { return w / (1.0 - theta_ * (1.0 - w)); }
  double psi_derivative(double w) const override {
    const double d = 1.0 - theta_ * (1.0 - w);
    return (1.0 - theta_) / (d * d);
  }
  double psi_inverse(double z) const override { return z * (1.0 - theta_) / (1.0 - theta_ * z); }
  double psi_inverse_derivative(double z) const override {
    const double d = 1.0 - theta_ * z;
    return (1.0 - theta_) / (d * d);
  }
  std::string family() const override { return "amh"; }
  double parameter() const override { return theta_; }

 private:
  double theta_;
};

}  // namespace

std::shared_ptr<const ArchimedeanGenerator> make_frank_generator(double delta) {
  if (!(delta != 0.0) || !std::isfinite(delta)) {
    throw InputError("Frank copula parameter delta = " + format_number(delta) + ": must be finite and non-zero");
  }
  return std::make_shared<FrankGenerator>(delta);
}
std::shared_ptr<const ArchimedeanGenerator> make_clayton_generator(double theta) {
  if (!(theta > 0.0) || !std::isfinite(theta)) {
    throw InputError("Clayton copula parameter = " + format_number(theta) + ": must be > 0");
  }
  return std::make_shared<ClaytonGenerator>(theta);
}
std::shared_ptr<const ArchimedeanGenerator> make_gumbel_generator(double theta) {
  if (!(theta >= 1.0) || !std::isfinite(theta)) {
    throw InputError("Gumbel copula parameter = " + format_number(theta) + ": must be >= 1");
  }
  return std::make_shared<GumbelGenerator>(theta);
}
std::shared_ptr<const ArchimedeanGenerator> make_amh_generator(double theta) {
  if (!(theta >= 0.0 && theta < 1.0)) {
    throw InputError("Ali-Mikhail-Haq copula parameter = " + format_number(theta) + ": must be in [0, 1)");
  }
  return std::make_shared<AmhGenerator>(theta);
}

const std::vector<std::string>& generator_families() {
  static const std::vector<std::string> names{"frank", "clayton", "gumbel", "amh"};
  return names;
}

std::shared_ptr<const ArchimedeanGenerator> make_generator(const std::string& family, double parameter,
                                                           int dimension) {
  if (family == "frank") {
    // The n-dimensional Frank copula is a copula only for δ > 0 when n ≥ 3.
    if (dimension >= 3 && !(parameter > 0.0)) {
      throw InputError("Frank copula parameter delta = " + format_number(parameter) + ": must be > 0 for " +
                       std::to_string(dimension) + " objectives (an n-dimensional Frank copula needs delta > 0)");
    }
    return make_frank_generator(parameter);
  }
  if (family == "clayton") return make_clayton_generator(parameter);
  if (family == "gumbel") return make_gumbel_generator(parameter);
  if (family == "amh") return make_amh_generator(parameter);
  throw InputError("copula family '" + family + "': unknown; choose one of frank, clayton, gumbel, amh");
}

UtilityCopula::UtilityCopula(const AttributeVector& indifference,
                             std::shared_ptr<const ArchimedeanGenerator> generator)
    : indifference_(indifference), generator_(std::move(generator)) {
  const int n = static_cast<int>(indifference_.size());
  if (n < 1 || n > kMaxAttributes) {
    throw InputError("utility copula with " + std::to_string(n) + " attributes: need 1 to " +
                     std::to_string(kMaxAttributes));
  }
  if (!generator_) throw InputError("utility copula: no generator given");
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = indifference_[i];
    if (!(u >= 0.0 && u < 1.0)) {
      throw InputError("indifference probability U_" + std::to_string(i + 1) + " = " + format_number(u) +
                       ": must be in [0, 1)");
    }
    sum += u;
  }
  l_.resize(n);
  if (n == 1) {
    // One attribute: C1(w) = w; there is no trade-off to assess.
    if (indifference_[0] != 0.0) {
      throw InputError("indifference probability U_1 = " + format_number(indifference_[0]) +
                       ": a single objective has no trade-off, U_1 must be 0");
    }
    l_[0] = 0.0;
    a_ = 1.0;
    product_at_l_ = 0.0;
    return;
  }
  if (!(sum < n - 1.0)) {
    throw InputError("indifference probabilities sum to " + format_number(sum) +
                     ": equation (16) has a solution only when the sum is < n - 1 = " + std::to_string(n - 1));
  }
  // SPEC [R1]: with t = 1/a and l_i = 1 − (1 − U_i) t, solve f(t) = (1 − C(l(t)))/t − 1 = 0 on (0, 1].
  // f(1) = −C(U) ≤ 0 and f(0+) = n − 1 − ΣU > 0.
  AttributeVector l(n);
  auto set_l = [&](double t) {
    for (int i = 0; i < n; ++i) l[i] = 1.0 - (1.0 - indifference_[i]) * t;
  };
  auto f = [&](double t) {
    set_l(t);
    return (1.0 - sklar(l)) / t - 1.0;
  };
  double hi = 1.0;
  double lo = 0.5;
  if (f(hi) < 0.0) {
    int halvings = 0;
    while (f(lo) <= 0.0) {
      hi = lo;
      lo *= 0.5;
      if (++halvings > 1000) throw InputError("equation (16): no root found for these indifference probabilities");
    }
    for (int iter = 0; iter < 200; ++iter) {
      const double mid = 0.5 * (lo + hi);
      if (mid <= lo || mid >= hi) break;
      (f(mid) > 0.0 ? lo : hi) = mid;
    }
  }
  set_l(hi);
  l_ = l;
  product_at_l_ = 1.0;
  for (int i = 0; i < n; ++i) product_at_l_ *= generator_->psi(l_[i]);
  a_ = 1.0 / (1.0 - generator_->psi_inverse(product_at_l_));  // (14)
}

double UtilityCopula::sklar(const AttributeVector& u) const {
  double product = 1.0;
  for (int i = 0; i < u.size(); ++i) product *= generator_->psi(u[i]);
  return generator_->psi_inverse(product);
}

double UtilityCopula::generator_product(const AttributeVector& w, AttributeVector* psi_values) const {
  const int n = dimension();
  double product = 1.0;
  for (int i = 0; i < n; ++i) {
    const double u = l_[i] + (1.0 - l_[i]) * w[i];
    const double p = generator_->psi(u);
    if (psi_values) (*psi_values)[i] = p;
    product *= p;
  }
  return product;
}

double UtilityCopula::operator()(const AttributeVector& w) const {
  const double product = generator_product(w, nullptr);
  return a_ * generator_->psi_inverse_difference(product, product_at_l_);
}

AttributeVector UtilityCopula::gradient(const AttributeVector& w) const {
  const int n = dimension();
  AttributeVector psi_values(n);
  const double product = generator_product(w, &psi_values);
  const double outer = generator_->psi_inverse_derivative(product);
  // Products of all ψ values but one, without dividing (a ψ value may be 0).
  AttributeVector grad(n);
  double prefix = 1.0;
  for (int k = 0; k < n; ++k) {
    grad[k] = prefix;
    prefix *= psi_values[k];
  }
  double suffix = 1.0;
  for (int k = n - 1; k >= 0; --k) {
    const double u = l_[k] + (1.0 - l_[k]) * w[k];
    grad[k] *= suffix * outer * generator_->psi_derivative(u) * a_ * (1.0 - l_[k]);
    suffix *= psi_values[k];
  }
  return grad;
}

double UtilityCopula::goal(const AttributeVector& v) const {
  AttributeVector w = (-v.array()).exp().matrix();
  const double c1 = (*this)(w);
  return c1 > 0.0 ? -std::log(c1) : std::numeric_limits<double>::infinity();
}

double UtilityCopula::goal_and_weights(const AttributeVector& v, AttributeVector* weights) const {
  const int n = dimension();
  AttributeVector w = (-v.array()).exp().matrix();
  const double c1 = (*this)(w);
  if (weights) {
    // ∂ρ/∂v_k = −(1/C1)·∂C1/∂w_k·∂w_k/∂v_k = (∂C1/∂w_k)·e^{−v_k}/C1 (46).
    *weights = gradient(w);
    for (int k = 0; k < n; ++k) (*weights)[k] = c1 > 0.0 ? (*weights)[k] * w[k] / c1 : 0.0;
  }
  return c1 > 0.0 ? -std::log(c1) : std::numeric_limits<double>::infinity();
}

AttributeVector UtilityCopula::goal_weights(const AttributeVector& v) const {
  AttributeVector weights;
  goal_and_weights(v, &weights);
  return weights;
}

AttributeVector UtilityCopula::objective_bounds(double c1) const {
  const int n = dimension();
  AttributeVector eps(n);
  for (int j = 0; j < n; ++j) {
    const double u = indifference_[j];
    eps[j] = c1 > u ? -std::log((c1 - u) / (1.0 - u)) : std::numeric_limits<double>::infinity();
  }
  return eps;
}

double UtilityCopula::epsilon(const AttributeVector& eps_per_objective) const {
  const int n = dimension();
  if (eps_per_objective.size() != n) {
    throw InputError("epsilon: got " + std::to_string(eps_per_objective.size()) + " bounds for " +
                     std::to_string(n) + " objectives");
  }
  double eps = std::numeric_limits<double>::infinity();
  for (int j = 0; j < n; ++j) {
    const double e = eps_per_objective[j];
    if (!(e >= 0.0)) {
      throw InputError("epsilon: bound eps_" + std::to_string(j + 1) + " = " + format_number(e) + ": must be >= 0");
    }
    // (44): −ln(1 − a(1 − l_j)(1 − e^{−ε_j})).
    eps = std::min(eps, -std::log1p(a_ * (1.0 - l_[j]) * std::expm1(-e)));
  }
  return eps;
}

}  // namespace copulacov
