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

// Frank (15). With c = 1 − e^{−δ}: ψ(w) = (1 − e^{−δw})/c, so φ(w) = −ln((1 − e^{−δw})/c) and
// φ⁻¹(s) = −ln(1 − e^{−s} c)/δ.
class FrankGenerator final : public ArchimedeanGenerator {
 public:
  explicit FrankGenerator(double delta) : delta_(delta), c_(-std::expm1(-delta)) {}
  double phi(double w) const override { return -std::log(-std::expm1(-delta_ * w) / c_); }
  double phi_derivative(double w) const override { return -delta_ / std::expm1(delta_ * w); }
  double phi_inverse(double s) const override { return -std::log1p(-std::exp(-s) * c_) / delta_; }
  double phi_inverse_derivative(double s) const override {
    const double z = std::exp(-s);
    return -z * c_ / (delta_ * (1.0 - z * c_));
  }
  double phi_inverse_difference(double s1, double s0) const override {
    if (!std::isfinite(s0)) return phi_inverse(s1);
    // −(1/δ)·ln((1 − z1 c)/(1 − z0 c)) with z = e^{−s}, written with log1p of the small relative change.
    const double z0 = std::exp(-s0);
    const double z0_minus_z1 = -z0 * std::expm1(s0 - s1);
    return -std::log1p(z0_minus_z1 * c_ / (1.0 - z0 * c_)) / delta_;
  }
  std::string family() const override { return "frank"; }
  double parameter() const override { return delta_; }

 private:
  double delta_;
  double c_;
};

// Clayton: φ(w) = (w^{−θ} − 1)/θ.
class ClaytonGenerator final : public ArchimedeanGenerator {
 public:
  explicit ClaytonGenerator(double theta) : theta_(theta) {}
  double phi(double w) const override { return (std::pow(w, -theta_) - 1.0) / theta_; }
  double phi_derivative(double w) const override { return -std::pow(w, -theta_ - 1.0); }
  double phi_inverse(double s) const override { return std::pow(1.0 + theta_ * s, -1.0 / theta_); }
  double phi_inverse_derivative(double s) const override { return -std::pow(1.0 + theta_ * s, -1.0 / theta_ - 1.0); }
  std::string family() const override { return "clayton"; }
  double parameter() const override { return theta_; }

 private:
  double theta_;
};

// Gumbel–Hougaard: φ(w) = (−ln w)^θ.
class GumbelGenerator final : public ArchimedeanGenerator {
 public:
  explicit GumbelGenerator(double theta) : theta_(theta) {}
  double phi(double w) const override { return std::pow(-std::log(w), theta_); }
  double phi_derivative(double w) const override {
    if (w >= 1.0) return theta_ == 1.0 ? -1.0 : 0.0;
    return -theta_ * std::pow(-std::log(w), theta_ - 1.0) / w;
  }
  double phi_inverse(double s) const override { return std::exp(-std::pow(s, 1.0 / theta_)); }
  double phi_inverse_derivative(double s) const override {
    return -phi_inverse(s) * std::pow(s, 1.0 / theta_ - 1.0) / theta_;
  }
  std::string family() const override { return "gumbel"; }
  double parameter() const override { return theta_; }

 private:
  double theta_;
};

// Ali–Mikhail–Haq: ψ(w) = w / (1 − θ(1 − w)), φ(w) = ln(1 − θ(1 − w)) − ln w.
class AmhGenerator final : public ArchimedeanGenerator {
 public:
  explicit AmhGenerator(double theta) : theta_(theta) {}
  double phi(double w) const override { return std::log1p(-theta_ * (1.0 - w)) - std::log(w); }
  double phi_derivative(double w) const override { return theta_ / (1.0 - theta_ * (1.0 - w)) - 1.0 / w; }
  double phi_inverse(double s) const override {
    const double z = std::exp(-s);
    return z * (1.0 - theta_) / (1.0 - theta_ * z);
  }
  double phi_inverse_derivative(double s) const override {
    const double z = std::exp(-s);
    const double d = 1.0 - theta_ * z;
    return -z * (1.0 - theta_) / (d * d);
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

std::shared_ptr<const ArchimedeanGenerator> make_generator(const std::string& family, double parameter, int dimension) {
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

UtilityCopula::UtilityCopula(const AttributeVector& indifference, std::shared_ptr<const ArchimedeanGenerator> generator)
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
    sum_at_l_ = generator_->phi(0.0);
    remember_values_at_one();
    return;
  }
  if (!(sum < n - 1.0)) {
    throw InputError("indifference probabilities sum to " + format_number(sum) +
                     ": equation (16) has a solution only when the sum is < n - 1 = " + std::to_string(n - 1));
  }
  // SPEC [R1]: with t = 1/a and l_i = 1 − (1 − U_i) t, solve f(t) = (1 − C(l(t)))/t − 1 = 0 on (0, 1].
  // f(1) = −C(U) ≤ 0 and, for Frank, f(0+) = n − 1 − ΣU > 0.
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
      if (++halvings > 60) {
        throw InputError("indifference probabilities: equation (16) has no solution for them with the " +
                         generator_->family() + " copula (parameter " + format_number(generator_->parameter()) + ")");
      }
    }
    for (int iter = 0; iter < 200; ++iter) {
      const double mid = 0.5 * (lo + hi);
      if (mid <= lo || mid >= hi) break;
      (f(mid) > 0.0 ? lo : hi) = mid;
    }
  }
  set_l(hi);
  l_ = l;
  sum_at_l_ = 0.0;
  for (int i = 0; i < n; ++i) sum_at_l_ += generator_->phi(l_[i]);
  a_ = 1.0 / (1.0 - generator_->phi_inverse(sum_at_l_));  // (14)
  // Without a root (e.g. Gumbel, whose upper-tail dependence keeps f < 0 on (0, 1]), rounding near t = 0
  // fakes a sign change; such an (a, l) violates (16), so reject it.
  for (int i = 0; i < n; ++i) {
    if (!(std::abs(a_ * (1.0 - l_[i]) - (1.0 - indifference_[i])) <= 1e-8)) {
      throw InputError("indifference probabilities: equation (16) has no solution for them with the " +
                       generator_->family() + " copula (parameter " + format_number(generator_->parameter()) + ")");
    }
  }
  remember_values_at_one();
}

void UtilityCopula::remember_values_at_one() {
  const int n = dimension();
  u_at_one_.resize(n);
  phi_at_one_.resize(n);
  phi_derivative_at_one_.resize(n);
  for (int i = 0; i < n; ++i) {
    u_at_one_[i] = l_[i] + (1.0 - l_[i]) * 1.0;  // as generator_sum computes it
    phi_at_one_[i] = generator_->phi(u_at_one_[i]);
    phi_derivative_at_one_[i] = generator_->phi_derivative(u_at_one_[i]);
  }
}

double UtilityCopula::sklar(const AttributeVector& u) const {
  double s = 0.0;
  for (int i = 0; i < u.size(); ++i) s += generator_->phi(u[i]);
  return generator_->phi_inverse(s);
}

double UtilityCopula::generator_sum(const AttributeVector& w, AttributeVector* u) const {
  const int n = dimension();
  double s = 0.0;
  for (int i = 0; i < n; ++i) {
    const double ui = l_[i] + (1.0 - l_[i]) * w[i];
    (*u)[i] = ui;
    s += ui == u_at_one_[i] ? phi_at_one_[i] : generator_->phi(ui);
  }
  return s;
}

double UtilityCopula::outer_slope(double s) const {
  return s != 0.0 && std::isfinite(s) ? generator_->phi_inverse_derivative(s) : 0.0;
}

double UtilityCopula::sklar_partial(const AttributeVector& u, double s, int k, double outer) const {
  // ∂C/∂u_k = (φ⁻¹)′(Σ φ)·φ′(u_k), outer = (φ⁻¹)′(Σ φ).
  if (s == 0.0) return 1.0;  // every u_i = 1: C(u_k, 1, …, 1) = u_k
  if (std::isfinite(s)) {
    return outer * (u[k] == u_at_one_[k] ? phi_derivative_at_one_[k] : generator_->phi_derivative(u[k]));
  }
  // Some u_i = 0, so C = 0. Only u_k = 0 itself can leave a slope: the limit C(ε, u_−k)/ε.
  if (u[k] != 0.0) return 0.0;
  double rest = 0.0;
  for (int i = 0; i < u.size(); ++i) {
    if (i != k) rest += generator_->phi(u[i]);
  }
  if (!std::isfinite(rest)) return 0.0;
  const double eps = 1e-12;
  return generator_->phi_inverse(rest + generator_->phi(eps)) / eps;
}

double UtilityCopula::operator()(const AttributeVector& w) const {
  AttributeVector u(dimension());
  return value_from_sum(generator_sum(w, &u));
}

AttributeVector UtilityCopula::gradient(const AttributeVector& w) const {
  const int n = dimension();
  AttributeVector u(n);
  const double s = generator_sum(w, &u);
  AttributeVector grad(n);
  const double outer = outer_slope(s);
  for (int k = 0; k < n; ++k) grad[k] = partial_from_sum(u, s, k, outer);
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
  AttributeVector u(n);
  const double s = generator_sum(w, &u);
  const double c1 = value_from_sum(s);
  if (weights) {
    // ∂ρ/∂v_k = −(1/C1)·∂C1/∂w_k·∂w_k/∂v_k = (∂C1/∂w_k)·e^{−v_k}/C1 (46).
    weights->resize(n);
    const double outer = c1 > 0.0 ? outer_slope(s) : 0.0;
    for (int k = 0; k < n; ++k) (*weights)[k] = c1 > 0.0 ? partial_from_sum(u, s, k, outer) * w[k] / c1 : 0.0;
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
    // C1 can exceed 1 by an ulp; the bound is then 0, never a negative number.
    eps[j] = c1 > u ? std::max(0.0, -std::log((c1 - u) / (1.0 - u))) : std::numeric_limits<double>::infinity();
  }
  return eps;
}

double UtilityCopula::epsilon(const AttributeVector& eps_per_objective) const {
  const int n = dimension();
  if (eps_per_objective.size() != n) {
    throw InputError("epsilon: got " + std::to_string(eps_per_objective.size()) + " bounds for " + std::to_string(n) +
                     " objectives");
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
