// Utility copula (SPEC §1, eqs. 12–16, 39–44): generators, the Class-1 copula, its parameters, goal,
// gradients and bounds. Reference values come from SPEC.md or from closed forms written here.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <ostream>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "copulacov/copula.hpp"
#include "copulacov/errors.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::attributes;
using testing::uniform;
using testing::uniform_int;

// ---- Independent reference implementation of the Frank copula (15) and C1 (12)–(14). ----
double frank_psi(double w, double delta) { return (1.0 - std::exp(-delta * w)) / (1.0 - std::exp(-delta)); }
double frank_psi_inverse(double z, double delta) { return -std::log(1.0 - z * (1.0 - std::exp(-delta))) / delta; }
double frank_sklar(const AttributeVector& u, double delta) {
  double p = 1.0;
  for (Eigen::Index i = 0; i < u.size(); ++i) p *= frank_psi(u[i], delta);
  return frank_psi_inverse(p, delta);
}
// Closed-form bivariate Frank copula (SPEC brief).
double frank_bivariate(double u, double v, double delta) {
  return -std::log(1.0 + std::expm1(-delta * u) * std::expm1(-delta * v) / std::expm1(-delta)) / delta;
}

UtilityCopula frank_copula(const AttributeVector& U, double delta) {
  return UtilityCopula(U, make_generator("frank", delta, static_cast<int>(U.size())));
}

const AttributeVector kPaperU = attributes({0.3, 0.65, 0.01, 0.01});

// Random indifference probabilities with all U_i > 0 and Σ U_i < n − 1 (with a margin).
AttributeVector random_indifference(std::mt19937& rng, int n) {
  AttributeVector U(n);
  for (;;) {
    for (int i = 0; i < n; ++i) U[i] = uniform(rng, 0.001, 0.99);
    if (U.sum() < n - 1.0 - 0.01) return U;
  }
}

AttributeVector ones(int n) { return AttributeVector::Ones(n); }

// 2-D H-volume of f over [x0, x1] × [y0, y1] in coordinates (p, q), the others fixed at `base`.
template <class F>
double h_volume(const F& f, AttributeVector base, int p, int q, double x0, double x1, double y0, double y1) {
  auto at = [&](double x, double y) {
    base[p] = x;
    base[q] = y;
    return f(base);
  };
  return at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
}

TEST(Copula, PaperParametersMatchSpec) {
  const UtilityCopula dut = frank_copula(kPaperU, 1.0);
  // SPEC §1: a ≈ 1.0000490, l ≈ (0.300034, 0.650017, 0.010049, 0.010049).
  EXPECT_NEAR(dut.a(), 1.0000490, 5e-8);
  EXPECT_NEAR(dut.b(), 1.0 - dut.a(), 1e-15);
  const AttributeVector expected_l = attributes({0.300034, 0.650017, 0.010049, 0.010049});
  ASSERT_EQ(dut.l().size(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(dut.l()[i], expected_l[i], 5e-7) << "l_" << i + 1;
  // "For the paper's settings a − 1 is between 1e−8 and 5e−2 and l_i ≈ U_i".
  EXPECT_GT(dut.a() - 1.0, 1e-8);
  EXPECT_LT(dut.a() - 1.0, 5e-2);
  // (16) and (14), with the reference Frank copula.
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(dut.a() * (1.0 - dut.l()[i]), 1.0 - kPaperU[i], 1e-12);
  EXPECT_NEAR(dut.a(), 1.0 / (1.0 - frank_sklar(dut.l(), 1.0)), 1e-12);
}

TEST(Copula, BoundaryConditionsForPaperSettings) {
  const UtilityCopula dut = frank_copula(kPaperU, 1.0);
  EXPECT_NEAR(dut(ones(4)), 1.0, 1e-15);
  const double at_zero = dut(AttributeVector::Zero(4));
  EXPECT_GE(at_zero, 0.0);  // the naive a·C + b gives ≈ −3e−13 (SPEC §1)
  EXPECT_NEAR(at_zero, 0.0, 1e-15);
  for (int i = 0; i < 4; ++i) {
    AttributeVector w = ones(4);
    w[i] = 0.0;
    EXPECT_NEAR(dut(w), kPaperU[i], 1e-12) << "U_" << i + 1;
  }
  // C1 against the reference C1 = a·(C(l + (1 − l)w) − C(l)) at a few interior points.
  std::mt19937 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    AttributeVector w(4);
    for (int i = 0; i < 4; ++i) w[i] = uniform(rng, 0.0, 1.0);
    const AttributeVector u = (dut.l().array() + (1.0 - dut.l().array()) * w.array()).matrix();
    const double expected = dut.a() * (frank_sklar(u, 1.0) - frank_sklar(dut.l(), 1.0));
    EXPECT_NEAR(dut(w), expected, 1e-12);
    EXPECT_NEAR(dut.sklar(u), frank_sklar(u, 1.0), 1e-13);
  }
  // Theorem 1's bound fails for C1 (SPEC §1 note): one infinite v leaves ρ finite, −ln U_1.
  const double rho = dut.goal(attributes({std::numeric_limits<double>::infinity(), 0.0, 0.0, 0.0}));
  EXPECT_NEAR(rho, -std::log(kPaperU[0]), 1e-12);
  EXPECT_NEAR(dut.goal(AttributeVector::Zero(4)), 0.0, 1e-15);
}

TEST(Copula, RandomParametersSolveIndifferenceEquations) {
  std::mt19937 rng(2024);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = uniform_int(rng, 2, 4);
    const AttributeVector U = random_indifference(rng, n);
    const double delta = uniform(rng, 0.1, 5.0);
    const UtilityCopula dut = frank_copula(U, delta);
    SCOPED_TRACE(::testing::Message() << "trial " << trial << " n=" << n << " delta=" << delta);
    ASSERT_EQ(dut.dimension(), n);
    EXPECT_GT(dut.a() - 1.0, 0.0);
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(dut.a() * (1.0 - dut.l()[i]), 1.0 - U[i], 1e-10);  // (16)
      EXPECT_GE(dut.l()[i], 0.0);
      EXPECT_LT(dut.l()[i], 1.0);
    }
    EXPECT_NEAR(1.0 / dut.a(), 1.0 - frank_sklar(dut.l(), delta), 1e-10);  // (14)
    // Boundary conditions.
    EXPECT_NEAR(dut(ones(n)), 1.0, 1e-13);
    EXPECT_GE(dut(AttributeVector::Zero(n)), 0.0);
    EXPECT_NEAR(dut(AttributeVector::Zero(n)), 0.0, 1e-15);
    for (int i = 0; i < n; ++i) {
      AttributeVector w = ones(n);
      w[i] = 0.0;
      EXPECT_NEAR(dut(w), U[i], 1e-10);
    }
  }
}

TEST(Copula, GradientMatchesFiniteDifferencesAndIsNonNegative) {
  std::mt19937 rng(7);
  const double step = 1e-6;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = uniform_int(rng, 2, 4);
    const AttributeVector U = trial == 0 ? kPaperU : random_indifference(rng, n);
    const UtilityCopula dut = frank_copula(U, trial == 0 ? 1.0 : uniform(rng, 0.1, 5.0));
    const int dim = dut.dimension();
    // ∂C1/∂w ≥ 0 on the whole cube, corners and faces included.
    AttributeVector w(dim);
    for (int i = 0; i < dim; ++i) w[i] = uniform_int(rng, 0, 3) == 0 ? 0.0 : uniform(rng, 0.0, 1.0);
    const AttributeVector g_any = dut.gradient(w);
    for (int i = 0; i < dim; ++i) EXPECT_GE(g_any[i], 0.0);
    // Central differences in the interior.
    for (int i = 0; i < dim; ++i) w[i] = uniform(rng, 0.05, 0.95);
    const AttributeVector g = dut.gradient(w);
    ASSERT_EQ(g.size(), dim);
    for (int k = 0; k < dim; ++k) {
      AttributeVector plus = w;
      AttributeVector minus = w;
      plus[k] += step;
      minus[k] -= step;
      const double fd = (dut(plus) - dut(minus)) / (2.0 * step);
      EXPECT_NEAR(g[k], fd, 1e-6 * (1.0 + std::abs(fd))) << "trial " << trial << " k=" << k;
      EXPECT_GE(g[k], 0.0);
    }
  }
}

TEST(Copula, GoalWeightsMatchFiniteDifferencesOfGoal) {
  std::mt19937 rng(99);
  const double step = 1e-6;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = uniform_int(rng, 2, 4);
    const AttributeVector U = trial == 0 ? kPaperU : random_indifference(rng, n);
    const double delta = trial == 0 ? 1.0 : uniform(rng, 0.1, 5.0);
    const UtilityCopula dut = frank_copula(U, delta);
    const int dim = dut.dimension();
    AttributeVector v(dim);
    for (int i = 0; i < dim; ++i) v[i] = uniform(rng, 0.0, 3.0);
    AttributeVector weights;
    const double rho = dut.goal_and_weights(v, &weights);
    EXPECT_DOUBLE_EQ(rho, dut.goal(v));
    const AttributeVector c = dut.goal_weights(v);
    // (43) with the reference copula.
    const AttributeVector w = (-v.array()).exp().matrix();
    const AttributeVector u = (dut.l().array() + (1.0 - dut.l().array()) * w.array()).matrix();
    const double c1 = dut.a() * (frank_sklar(u, delta) - frank_sklar(dut.l(), delta));
    EXPECT_NEAR(rho, -std::log(c1), 1e-10);
    for (int k = 0; k < dim; ++k) {
      AttributeVector plus = v;
      AttributeVector minus = v;
      plus[k] += step;
      minus[k] -= step;
      const double fd = (dut.goal(plus) - dut.goal(minus)) / (2.0 * step);
      EXPECT_NEAR(c[k], fd, 1e-6 * (1.0 + std::abs(fd))) << "trial " << trial << " k=" << k;
      EXPECT_NEAR(weights[k], c[k], 1e-15);
      EXPECT_GE(c[k], 0.0);
    }
  }
}

TEST(Copula, FrankSklarPartMatchesClosedFormBivariateFrank) {
  std::mt19937 rng(5);
  for (double delta : {-4.0, -0.5, 0.3, 1.0, 2.5, 8.0}) {
    const UtilityCopula dut(attributes({0.2, 0.3}), make_generator("frank", delta, 2));
    EXPECT_EQ(dut.generator().family(), "frank");
    EXPECT_DOUBLE_EQ(dut.generator().parameter(), delta);
    for (int trial = 0; trial < 100; ++trial) {
      const double u = uniform(rng, 0.0, 1.0);
      const double v = uniform(rng, 0.0, 1.0);
      EXPECT_NEAR(dut.sklar(attributes({u, v})), frank_bivariate(u, v, delta), 1e-13) << "delta=" << delta;
      // Generator (15) and its inverse.
      EXPECT_NEAR(dut.generator().psi(u), frank_psi(u, delta), 1e-13);
      EXPECT_NEAR(dut.generator().phi_inverse(dut.generator().phi(u)), u, 1e-12);
    }
  }
}

TEST(Copula, HVolumesAreNonNegative) {
  std::mt19937 rng(17);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = uniform_int(rng, 2, 4);
    const AttributeVector U = random_indifference(rng, n);
    const UtilityCopula dut = frank_copula(U, uniform(rng, 0.1, 5.0));
    const int p = uniform_int(rng, 0, n - 1);
    int q = uniform_int(rng, 0, n - 2);
    if (q >= p) ++q;
    double x0 = uniform(rng, 0.0, 1.0), x1 = uniform(rng, 0.0, 1.0);
    double y0 = uniform(rng, 0.0, 1.0), y1 = uniform(rng, 0.0, 1.0);
    if (x0 > x1) std::swap(x0, x1);
    if (y0 > y1) std::swap(y0, y1);
    AttributeVector base(n);
    for (int i = 0; i < n; ++i) base[i] = uniform(rng, 0.0, 1.0);
    const double v_sklar = h_volume([&](const AttributeVector& u) { return dut.sklar(u); }, base, p, q, x0, x1, y0, y1);
    const double v_c1 = h_volume([&](const AttributeVector& w) { return dut(w); }, base, p, q, x0, x1, y0, y1);
    EXPECT_GE(v_sklar, -1e-14) << "trial " << trial;
    EXPECT_GE(v_c1, -1e-14) << "trial " << trial;
  }
}

TEST(Copula, ObjectivesAtTheirBestGiveTheSameGoalAndWeightsAsTheGeneratorDirectly) {
  // v_k = 0 (w_k = 1) is the common case (an objective at its best); the copula keeps φ and φ′ there. The goal
  // and weights must be the very numbers (46) gives through the generator itself, for every family, any
  // indifference probabilities, and any mix of objectives at and away from their best.
  std::mt19937 rng(59);
  const std::vector<std::pair<std::string, double>> families = {
      {"frank", 1.0}, {"frank", 7.5}, {"clayton", 2.0}, {"gumbel", 1.5}, {"amh", 0.6}};
  for (const auto& [family, parameter] : families) {
    int solvable = 0;
    for (int trial = 0; trial < 200; ++trial) {
      const int n = uniform_int(rng, 2, 5);
      std::unique_ptr<UtilityCopula> made;
      try {
        made = std::make_unique<UtilityCopula>(random_indifference(rng, n), make_generator(family, parameter, n));
      } catch (const InputError&) {
        continue;  // (16) has no solution for these U with this family (e.g. some for Gumbel)
      }
      ++solvable;
      const UtilityCopula& dut = *made;
      const ArchimedeanGenerator& g = dut.generator();
      AttributeVector v(n);
      for (int k = 0; k < n; ++k) v[k] = uniform_int(rng, 0, 1) == 0 ? 0.0 : uniform(rng, 0.0, 3.0);
      if (trial == 0) v.setZero();
      const AttributeVector w = (-v.array()).exp().matrix();
      AttributeVector u(n);
      double s = 0.0;
      double s_l = 0.0;
      for (int k = 0; k < n; ++k) {
        u[k] = dut.l()[k] + (1.0 - dut.l()[k]) * w[k];
        s += g.phi(u[k]);
        s_l += g.phi(dut.l()[k]);
      }
      const double c1 = dut.a() * g.phi_inverse_difference(s, s_l);
      ASSERT_GT(c1, 0.0);
      AttributeVector weights;
      EXPECT_EQ(dut.goal_and_weights(v, &weights), -std::log(c1)) << family << " v = " << v.transpose();
      const double outer = s != 0.0 ? g.phi_inverse_derivative(s) : 0.0;
      for (int k = 0; k < n; ++k) {
        const double sklar_partial = s == 0.0 ? 1.0 : outer * g.phi_derivative(u[k]);
        EXPECT_EQ(weights[k], dut.a() * (1.0 - dut.l()[k]) * sklar_partial * w[k] / c1) << family << " k = " << k;
      }
    }
    EXPECT_GE(solvable, 50) << family;
  }
}

TEST(Copula, InvalidInputsThrowInputError) {
  const auto frank2 = make_generator("frank", 1.0, 2);
  const auto frank4 = make_generator("frank", 1.0, 4);
  EXPECT_THROW(UtilityCopula(attributes({0.6, 0.5}), frank2), InputError);            // Σ U ≥ n − 1
  EXPECT_THROW(UtilityCopula(attributes({0.5, 0.5}), frank2), InputError);            // Σ U = n − 1
  EXPECT_THROW(UtilityCopula(attributes({0.9, 0.9, 0.9, 0.3}), frank4), InputError);  // Σ U = 3
  EXPECT_THROW(UtilityCopula(attributes({1.0, 0.0}), frank2), InputError);            // U outside [0, 1)
  EXPECT_THROW(UtilityCopula(attributes({-0.1, 0.2}), frank2), InputError);
  EXPECT_THROW(UtilityCopula(attributes({0.2, std::nan("")}), frank2), InputError);
  EXPECT_THROW(make_generator("frank", 0.0, 2), InputError);  // δ = 0
  EXPECT_THROW(make_frank_generator(0.0), InputError);
  EXPECT_THROW(make_generator("frank", -1.0, 4), InputError);  // δ < 0 with four objectives
  EXPECT_NO_THROW(make_generator("frank", -1.0, 2));           // fine in two dimensions
  EXPECT_THROW(make_generator("student", 1.0, 2), InputError);
  EXPECT_THROW(make_generator("clayton", 0.0, 2), InputError);
  EXPECT_THROW(make_generator("gumbel", 0.5, 2), InputError);
  EXPECT_THROW(make_generator("amh", 1.0, 2), InputError);
  // Σ U slightly below n − 1 is solvable (the paper's Σ U ≤ 1 is not necessary).
  EXPECT_NO_THROW(UtilityCopula(attributes({0.9, 0.9, 0.9, 0.25}), frank4));
}

TEST(Copula, EpsilonBoundImpliesPerObjectiveBounds) {
  std::mt19937 rng(44);
  int accomplished = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const int n = trial == 0 ? 4 : uniform_int(rng, 2, 4);
    const AttributeVector U = trial == 0 ? kPaperU : random_indifference(rng, n);
    const UtilityCopula dut = frank_copula(U, trial == 0 ? 1.0 : uniform(rng, 0.1, 5.0));
    AttributeVector eps_j(n);
    for (int j = 0; j < n; ++j) eps_j[j] = uniform(rng, 0.05, 3.0);
    const double eps = dut.epsilon(eps_j);
    // (44) with a(1 − l_j) = 1 − U_j.
    double expected = std::numeric_limits<double>::infinity();
    for (int j = 0; j < n; ++j) {
      expected = std::min(expected, -std::log(1.0 - (1.0 - U[j]) * (1.0 - std::exp(-eps_j[j]))));
    }
    EXPECT_NEAR(eps, expected, 1e-10 * (1.0 + expected));
    // Sample v; whenever ρ ≤ ε, every v_j ≤ ε_j (Definition 4).
    for (int s = 0; s < 400; ++s) {
      AttributeVector v(n);
      const int big = uniform_int(rng, 0, n - 1);
      for (int j = 0; j < n; ++j) v[j] = uniform(rng, 0.0, (j == big ? 2.0 : 0.2) * eps_j[j]);
      if (dut.goal(v) <= eps) {
        ++accomplished;
        for (int j = 0; j < n; ++j) EXPECT_LE(v[j], eps_j[j]) << "trial " << trial << " j=" << j;
      }
    }
    // The bound is sharp for the most demanding objective: just beyond ε_j with the others at 0, ρ > ε.
    for (int j = 0; j < n; ++j) {
      AttributeVector v = AttributeVector::Zero(n);
      v[j] = eps_j[j] * (1.0 + 1e-6);
      EXPECT_GT(dut.goal(v), eps);
    }
  }
  EXPECT_GT(accomplished, 1000);  // the implication was exercised
}

TEST(Copula, ObjectiveBoundsHoldAndAreTight) {
  std::mt19937 rng(45);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = trial == 0 ? 4 : uniform_int(rng, 2, 4);
    const AttributeVector U = trial == 0 ? kPaperU : random_indifference(rng, n);
    const UtilityCopula dut = frank_copula(U, trial == 0 ? 1.0 : uniform(rng, 0.1, 5.0));
    AttributeVector v(n);
    for (int j = 0; j < n; ++j) v[j] = uniform(rng, 0.0, 2.0);
    const double c1 = dut((-v.array()).exp().matrix());
    const AttributeVector bounds = dut.objective_bounds(c1);
    ASSERT_EQ(bounds.size(), n);
    for (int j = 0; j < n; ++j) {
      EXPECT_LE(v[j], bounds[j] + 1e-12) << "trial " << trial << " j=" << j;  // (42)
      if (c1 > U[j]) {
        EXPECT_NEAR(bounds[j], -std::log((c1 - U[j]) / (1.0 - U[j])), 1e-12 * (1.0 + bounds[j]));
      } else {
        EXPECT_EQ(bounds[j], std::numeric_limits<double>::infinity());
      }
    }
    // With only v_j non-zero, C1 = U_j + (1 − U_j)e^{−v_j}, so the bound (42) is exactly v_j.
    const int j = uniform_int(rng, 0, n - 1);
    AttributeVector single = AttributeVector::Zero(n);
    single[j] = v[j];
    const double c1_single = dut((-single.array()).exp().matrix());
    EXPECT_NEAR(c1_single, U[j] + (1.0 - U[j]) * std::exp(-v[j]), 1e-12);
    EXPECT_NEAR(dut.objective_bounds(c1_single)[j], v[j], 1e-9);
  }
}

// ---- Other Archimedean families. ----
struct FamilyCase {
  const char* family;
  double parameter;
};

void PrintTo(const FamilyCase& f, std::ostream* os) { *os << f.family << "(" << f.parameter << ")"; }

// Closed-form bivariate copulas of the families, from their generators in copula.hpp.
double bivariate_reference(const FamilyCase& f, double u, double v) {
  const double t = f.parameter;
  const std::string name = f.family;
  if (name == "clayton") return std::pow(std::pow(u, -t) + std::pow(v, -t) - 1.0, -1.0 / t);
  if (name == "gumbel") return std::exp(-std::pow(std::pow(-std::log(u), t) + std::pow(-std::log(v), t), 1.0 / t));
  if (name == "amh") return u * v / (1.0 - t * (1.0 - u) * (1.0 - v));
  return frank_bivariate(u, v, t);
}

double psi_reference(const FamilyCase& f, double w) {
  const double t = f.parameter;
  const std::string name = f.family;
  if (name == "clayton") return std::exp(-(std::pow(w, -t) - 1.0) / t);
  if (name == "gumbel") return std::exp(-std::pow(-std::log(w), t));
  if (name == "amh") return w / (1.0 - t * (1.0 - w));
  return frank_psi(w, t);
}

class OtherFamily : public ::testing::TestWithParam<FamilyCase> {};

TEST_P(OtherFamily, SatisfiesBoundaryConditions) {
  const FamilyCase f = GetParam();
  const UtilityCopula dut(kPaperU, make_generator(f.family, f.parameter, 4));
  EXPECT_EQ(dut.generator().family(), f.family);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(dut.a() * (1.0 - dut.l()[i]), 1.0 - kPaperU[i], 1e-10);  // (16)
  EXPECT_NEAR(dut(ones(4)), 1.0, 1e-12);
  EXPECT_GE(dut(AttributeVector::Zero(4)), 0.0);
  EXPECT_NEAR(dut(AttributeVector::Zero(4)), 0.0, 1e-12);
  for (int i = 0; i < 4; ++i) {
    AttributeVector w = ones(4);
    w[i] = 0.0;
    EXPECT_NEAR(dut(w), kPaperU[i], 1e-9) << "C1 with w_" << i + 1 << " = 0 must be U_" << i + 1;
  }
  // Monotone in each attribute; gradient against central differences (worst case over samples).
  std::mt19937 rng(3);
  double worst_fd = 0.0;
  double least_gradient = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    AttributeVector w(4);
    for (int i = 0; i < 4; ++i) w[i] = uniform(rng, 0.05, 0.95);
    const AttributeVector g = dut.gradient(w);
    for (int k = 0; k < 4; ++k) {
      AttributeVector plus = w;
      AttributeVector minus = w;
      plus[k] += 1e-6;
      minus[k] -= 1e-6;
      const double fd = (dut(plus) - dut(minus)) / 2e-6;
      least_gradient = std::min(least_gradient, g[k]);
      worst_fd = std::max(worst_fd, std::abs(g[k] - fd) / (1.0 + std::abs(fd)));
    }
  }
  EXPECT_GE(least_gradient, 0.0);
  EXPECT_LT(worst_fd, 1e-6);
}

TEST_P(OtherFamily, SklarPartMatchesClosedForm) {
  const FamilyCase f = GetParam();
  const UtilityCopula dut(attributes({0.01, 0.02}), make_generator(f.family, f.parameter, 2));
  std::mt19937 rng(4);
  double worst_psi = 0.0;
  double worst_copula = 0.0;
  double worst_margin = 0.0;
  double worst_at_u = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    const double u = uniform(rng, 0.001, 0.999);
    const double v = uniform(rng, 0.001, 0.999);
    worst_psi = std::max(worst_psi, std::abs(dut.generator().psi(u) - psi_reference(f, u)));
    worst_copula = std::max(worst_copula, std::abs(dut.sklar(attributes({u, v})) - bivariate_reference(f, u, v)));
    // Uniform margins: C(u, 1) = u.
    const double margin = std::abs(dut.sklar(attributes({u, 1.0})) - u);
    if (margin > worst_margin) {
      worst_margin = margin;
      worst_at_u = u;
    }
  }
  EXPECT_LT(worst_psi, 1e-12);
  EXPECT_LT(worst_copula, 1e-12);
  EXPECT_LT(worst_margin, 1e-12) << "C(u, 1) differs from u by " << worst_margin << " at u = " << worst_at_u;
}

std::string family_name(const ::testing::TestParamInfo<FamilyCase>& info) {
  std::string p = std::to_string(info.param.parameter);
  p.erase(p.find_last_not_of('0') + 1);
  if (p.back() == '.') p.pop_back();
  for (char& c : p) {
    if (c == '.') c = '_';
  }
  return std::string(info.param.family) + "_" + p;
}

INSTANTIATE_TEST_SUITE_P(Copula, OtherFamily,
                         ::testing::Values(FamilyCase{"clayton", 0.5}, FamilyCase{"clayton", 2.0},
                                           FamilyCase{"gumbel", 1.0}, FamilyCase{"gumbel", 1.5},
                                           FamilyCase{"gumbel", 3.0}, FamilyCase{"amh", 0.0}, FamilyCase{"amh", 0.5},
                                           FamilyCase{"amh", 0.9}),
                         family_name);

TEST(Copula, FamilyNames) {
  const auto& names = generator_families();
  for (const char* family : {"frank", "clayton", "gumbel", "amh"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), family), names.end()) << family;
    EXPECT_NO_THROW(make_generator(family, 0.5 + (std::string(family) == "gumbel" ? 1.0 : 0.0), 4)) << family;
  }
}

}  // namespace
}  // namespace copulacov

namespace copulacov {
namespace {

TEST(Copula, BoundsStayNonNegativeWhenC1RoundsAboveOne) {
  // C1 can come out an ulp above 1; (42) must then give 0, and (44) must accept it (a robot node once
  // stopped on this).
  const UtilityCopula dut(attributes({0.01, 0.97, 0.001, 0.01}), make_generator("frank", 1.0, 4));
  const AttributeVector bounds = dut.objective_bounds(1.0 + 4.0 * std::numeric_limits<double>::epsilon());
  for (Eigen::Index j = 0; j < bounds.size(); ++j) EXPECT_GE(bounds[j], 0.0);
  EXPECT_NO_THROW(dut.epsilon(bounds));
}

}  // namespace
}  // namespace copulacov
