#pragma once
/// @file
/// Archimedean generators and the Class-1 multiattribute utility copula (SPEC §1, eqs. 12–16, 39–44).

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "copulacov/types.hpp"

namespace copulacov {

/// An Archimedean generator. The paper writes the Sklar copula in multiplicative form,
/// C(u) = ψ⁻¹(∏ ψ(u_i)) (eq. 15 for Frank); the generator works with its logarithm φ = −ln ψ, so that
/// C(u) = φ⁻¹(Σ φ(u_i)) never underflows a product (Clayton's ψ is below 1e−300 for small arguments).
class ArchimedeanGenerator {
 public:
  virtual ~ArchimedeanGenerator() = default;
  /// φ(w) = −ln ψ(w): decreasing, φ(1) = 0, +∞ at w = 0 for strict generators.
  virtual double phi(double w) const = 0;
  /// dφ/dw ≤ 0.
  virtual double phi_derivative(double w) const = 0;
  /// φ⁻¹(s) for s ∈ [0, ∞].
  virtual double phi_inverse(double s) const = 0;
  /// dφ⁻¹/ds ≤ 0.
  virtual double phi_inverse_derivative(double s) const = 0;
  /// φ⁻¹(s1) − φ⁻¹(s0), accurate when s1 ≈ s0 (used for C(u) − C(l), SPEC §1).
  virtual double phi_inverse_difference(double s1, double s0) const { return phi_inverse(s1) - phi_inverse(s0); }
  /// The paper's ψ(w) = e^{−φ(w)} (eq. 15 for Frank).
  double psi(double w) const { return std::exp(-phi(w)); }
  virtual std::string family() const = 0;
  virtual double parameter() const = 0;
};

/// Frank / exponential generator (15): ψ(w) = (1 − e^{−δw}) / (1 − e^{−δ}), δ ≠ 0
/// (δ > 0 for three or more attributes).
std::shared_ptr<const ArchimedeanGenerator> make_frank_generator(double delta);
/// Clayton: ψ(w) = exp(−(w^{−θ} − 1)/θ), θ > 0.
std::shared_ptr<const ArchimedeanGenerator> make_clayton_generator(double theta);
/// Gumbel–Hougaard: ψ(w) = exp(−(−ln w)^θ), θ ≥ 1.
std::shared_ptr<const ArchimedeanGenerator> make_gumbel_generator(double theta);
/// Ali–Mikhail–Haq: ψ(w) = w / (1 − θ(1 − w)), 0 ≤ θ < 1.
std::shared_ptr<const ArchimedeanGenerator> make_amh_generator(double theta);
/// Generator by family name ("frank", "clayton", "gumbel", "amh"); throws InputError for an
/// unknown family or a parameter outside the family's range for `dimension` attributes.
std::shared_ptr<const ArchimedeanGenerator> make_generator(const std::string& family, double parameter, int dimension);
/// The family names make_generator accepts.
const std::vector<std::string>& generator_families();

/// Class-1 multiattribute utility copula (12)–(14): C1(w) = a·C(l + (1 − l)∘w) + b with
/// a = 1/(1 − C(l)), b = 1 − a, and a, l fixed by indifference probabilities U through (16).
class UtilityCopula {
 public:
  /// Solves (16) for a and l (SPEC [R1]); throws InputError when no solution exists
  /// (some U_i outside [0, 1), or Σ U_i ≥ n − 1).
  UtilityCopula(const AttributeVector& indifference, std::shared_ptr<const ArchimedeanGenerator> generator);

  int dimension() const { return static_cast<int>(indifference_.size()); }
  double a() const { return a_; }
  double b() const { return 1.0 - a_; }
  const AttributeVector& l() const { return l_; }
  const AttributeVector& indifference() const { return indifference_; }
  const ArchimedeanGenerator& generator() const { return *generator_; }

  /// Sklar copula C(u) = ψ⁻¹(∏ ψ(u_i)) = φ⁻¹(Σ φ(u_i)).
  double sklar(const AttributeVector& u) const;
  /// C1(w), evaluated as a·(C(u) − C(l)) to avoid the cancellation of a·C(u) + b (SPEC §1).
  double operator()(const AttributeVector& w) const;
  /// ∂C1/∂w_k for every k.
  AttributeVector gradient(const AttributeVector& w) const;
  /// Goal function (43): ρ = −ln C1(e^{−v}) (with w = e^{−v}, eq. 39).
  double goal(const AttributeVector& v) const;
  /// Goal and its weights c_k = ∂ρ/∂v_k = a(1 − l_k)·C_{,k}(u)·e^{−v_k} / C1 of (46), in one pass.
  double goal_and_weights(const AttributeVector& v, AttributeVector* weights) const;
  AttributeVector goal_weights(const AttributeVector& v) const;
  /// Per-objective bounds (42) for the current value c1 = C1: ε_j = −ln[(c1 − U_j)/(1 − U_j)],
  /// +∞ (vacuous) where c1 ≤ U_j.
  AttributeVector objective_bounds(double c1) const;
  /// The goal level (44) that guarantees every v_j ≤ ε_j: ε = min_j −ln(1 − a(1 − l_j)(1 − e^{−ε_j})).
  double epsilon(const AttributeVector& eps_per_objective) const;

 private:
  // u = l + (1 − l)∘w and Σ φ(u_i).
  double generator_sum(const AttributeVector& w, AttributeVector* u) const;
  // ∂C/∂u_k of the Sklar part at u, with s = Σ φ(u_i) and outer = outer_slope(s).
  double sklar_partial(const AttributeVector& u, double s, int k, double outer) const;
  // (φ⁻¹)′(s), the factor every ∂C/∂u_k shares, where it is used (s finite and not 0); else 0.
  double outer_slope(double s) const;
  // C1 (12) and ∂C1/∂w_k from u and s = Σ φ(u_i) of generator_sum: shared by operator(), gradient() and
  // goal_and_weights(), which compute u, s and outer_slope(s) once.
  double value_from_sum(double s) const { return a_ * generator_->phi_inverse_difference(s, sum_at_l_); }
  double partial_from_sum(const AttributeVector& u, double s, int k, double outer) const {
    return a_ * (1.0 - l_[k]) * sklar_partial(u, s, k, outer);
  }

  AttributeVector indifference_;
  std::shared_ptr<const ArchimedeanGenerator> generator_;
  double a_ = 1.0;
  AttributeVector l_;
  double sum_at_l_ = 0.0;  // Σ φ(l_i)
  // u_k at w_k = 1 (objective k at its best, v_k = 0: in the paper run 30–83 % of the steps, by objective)
  // and φ, φ′ there, computed once: generator_sum and sklar_partial take them for that u_k.
  AttributeVector u_at_one_;
  AttributeVector phi_at_one_;
  AttributeVector phi_derivative_at_one_;
  void remember_values_at_one();
};

}  // namespace copulacov
