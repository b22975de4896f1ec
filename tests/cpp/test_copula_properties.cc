// Property tests of the utility copula for every generator family (SPEC §1): Definition 3 (groundedness,
// uniform margins, n-increasing: full n-dimensional H-volumes ≥ 0 on random boxes, n = 2..4), the
// normalisation and indifference conditions of (16), the bounds (42)/(44), gradients against central
// differences, and finite, non-negative weights where w = e^{−v} underflows. Random parameters, random
// indifference probabilities and random points, from a fixed list of seeds so a failure reproduces.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "copulacov/copula.hpp"
#include "copulacov/errors.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::uniform;
using testing::uniform_int;

constexpr double kInf = std::numeric_limits<double>::infinity();
const std::vector<unsigned> kSeeds{101u, 202u, 303u};

// A random parameter inside the family's admissible range for n attributes.
double random_parameter(std::mt19937& rng, const std::string& family, int n) {
  if (family == "frank") {
    // Negative δ gives a copula only in two dimensions.
    return (n == 2 && uniform_int(rng, 0, 3) == 0) ? -uniform(rng, 0.1, 8.0) : uniform(rng, 0.1, 8.0);
  }
  if (family == "clayton") return uniform(rng, 0.1, 5.0);
  if (family == "gumbel") return uniform_int(rng, 0, 4) == 0 ? 1.0 : uniform(rng, 1.0, 5.0);
  return uniform_int(rng, 0, 4) == 0 ? 0.0 : uniform(rng, 0.0, 0.95);  // amh
}

AttributeVector random_indifference(std::mt19937& rng, int n) {
  AttributeVector U(n);
  for (;;) {
    for (int i = 0; i < n; ++i)
      U[i] = uniform_int(rng, 0, 5) == 0 ? uniform(rng, 0.0, 0.01) : uniform(rng, 0.001, 0.95);
    if (U.sum() < n - 1.0 - 0.02) return U;
  }
}

// One random utility copula of a family, or none when (16) has no solution for the drawn U (possible for
// families with upper-tail dependence, e.g. Gumbel; the constructor must then say so with InputError).
struct Draw {
  std::string family;
  double parameter = 0.0;
  AttributeVector U;
  std::shared_ptr<UtilityCopula> dut;
};

Draw draw(std::mt19937& rng, const std::string& family) {
  Draw d;
  d.family = family;
  const int n = uniform_int(rng, 2, 4);
  d.parameter = random_parameter(rng, family, n);
  d.U = random_indifference(rng, n);
  try {
    d.dut = std::make_shared<UtilityCopula>(d.U, make_generator(family, d.parameter, n));
  } catch (const InputError&) {
    d.dut.reset();
  }
  return d;
}

std::string describe(const Draw& d) {
  std::string s = d.family + "(" + std::to_string(d.parameter) + ") U = [";
  for (Eigen::Index i = 0; i < d.U.size(); ++i) s += (i ? ", " : "") + std::to_string(d.U[i]);
  return s + "]";
}

// Calls body(dut, draw, rng) for `trials` random draws of the family per seed of kSeeds (the seeds offset by
// `salt`), skipping unsolvable ones; returns how many were solvable.
template <class Body>
int for_each_draw(const std::string& family, unsigned salt, int trials, Body&& body) {
  int built = 0;
  for (unsigned seed : kSeeds) {
    std::mt19937 rng(seed + salt);
    for (int trial = 0; trial < trials; ++trial) {
      const Draw d = draw(rng, family);
      if (!d.dut) continue;
      ++built;
      SCOPED_TRACE(::testing::Message() << "seed " << seed << " + " << salt << " trial " << trial << " "
                                        << describe(d));
      body(*d.dut, d, rng);
    }
  }
  return built;
}

// Full n-dimensional H-volume of f over the box [lo, hi]: Σ over the 2^n vertices of sign·f(vertex), sign
// = (−1)^(number of coordinates taken from lo) (Definition 3, n-increasing).
template <class F>
double h_volume(const F& f, const AttributeVector& lo, const AttributeVector& hi) {
  const int n = static_cast<int>(lo.size());
  double sum = 0.0;
  for (int mask = 0; mask < (1 << n); ++mask) {
    AttributeVector vertex(n);
    int from_lo = 0;
    for (int i = 0; i < n; ++i) {
      const bool low = (mask >> i) & 1;
      vertex[i] = low ? lo[i] : hi[i];
      from_lo += low;
    }
    sum += (from_lo % 2 == 0 ? 1.0 : -1.0) * f(vertex);
  }
  return sum;
}

class FamilyProperties : public ::testing::TestWithParam<std::string> {};

TEST_P(FamilyProperties, SklarPartIsACopula) {
  // Definition 3: C(u) = 0 when some u_i = 0; C(1, …, u_k, …, 1) = u_k; H-volumes ≥ 0 on every box.
  const int built = for_each_draw(GetParam(), 0, 150, [](const UtilityCopula& dut, const Draw&, std::mt19937& rng) {
    const int n = dut.dimension();
    AttributeVector u(n);
    for (int i = 0; i < n; ++i) u[i] = uniform(rng, 0.0, 1.0);
    const int k = uniform_int(rng, 0, n - 1);
    AttributeVector grounded = u;
    grounded[k] = 0.0;
    EXPECT_EQ(dut.sklar(grounded), 0.0) << "grounded in u_" << k + 1;
    AttributeVector margin = AttributeVector::Ones(n);
    margin[k] = u[k];
    EXPECT_NEAR(dut.sklar(margin), u[k], 1e-12) << "margin " << k + 1;
    // Random boxes, sometimes with faces on the cube's boundary or a thin side.
    for (int box = 0; box < 10; ++box) {
      AttributeVector lo(n), hi(n);
      for (int i = 0; i < n; ++i) {
        double a = uniform(rng, 0.0, 1.0), b = uniform(rng, 0.0, 1.0);
        if (a > b) std::swap(a, b);
        if (uniform_int(rng, 0, 5) == 0) a = 0.0;
        if (uniform_int(rng, 0, 5) == 0) b = 1.0;
        if (uniform_int(rng, 0, 7) == 0) b = std::min(1.0, a + 1e-3);
        lo[i] = a;
        hi[i] = b;
      }
      const double volume = h_volume([&](const AttributeVector& x) { return dut.sklar(x); }, lo, hi);
      EXPECT_GE(volume, -1e-12) << "H-volume of C on [" << lo.transpose() << "] x [" << hi.transpose() << "]";
    }
    // The volume of the whole cube is 1 (C(1) − … = 1 by groundedness and margins).
    EXPECT_NEAR(h_volume([&](const AttributeVector& x) { return dut.sklar(x); }, AttributeVector::Zero(n),
                         AttributeVector::Ones(n)),
                1.0, 1e-12);
  });
  EXPECT_GT(built, 225) << "too few solvable draws";
}

TEST_P(FamilyProperties, UtilityCopulaMeetsNormalisationIndifferenceAndMonotonicity) {
  // (12)–(16): C1(1) = 1, C1(0) = 0, C1(w with w_i = 0, others 1) = U_i, a(1 − l_i) = 1 − U_i,
  // a = 1/(1 − C(l)); H-volumes of C1 ≥ 0 and ∂C1/∂w ≥ 0, matching central differences.
  for_each_draw(GetParam(), 1, 150, [](const UtilityCopula& dut, const Draw& d, std::mt19937& rng) {
    const int n = dut.dimension();
    EXPECT_NEAR(dut(AttributeVector::Ones(n)), 1.0, 1e-12);
    EXPECT_GE(dut(AttributeVector::Zero(n)), 0.0);
    EXPECT_NEAR(dut(AttributeVector::Zero(n)), 0.0, 1e-14);
    for (int i = 0; i < n; ++i) {
      AttributeVector w = AttributeVector::Ones(n);
      w[i] = 0.0;
      EXPECT_NEAR(dut(w), d.U[i], 1e-9) << "indifference U_" << i + 1;
      EXPECT_NEAR(dut.a() * (1.0 - dut.l()[i]), 1.0 - d.U[i], 1e-9) << "(16) for i = " << i + 1;
      EXPECT_GE(dut.l()[i], 0.0);
      EXPECT_LT(dut.l()[i], 1.0);
    }
    EXPECT_NEAR(1.0 / dut.a(), 1.0 - dut.sklar(dut.l()), 1e-12) << "(14)";
    // C1 at an interior point against its definition a·C(l + (1 − l)∘w) + b.
    AttributeVector w(n);
    for (int i = 0; i < n; ++i) w[i] = uniform(rng, 0.02, 0.98);
    const AttributeVector u = (dut.l().array() + (1.0 - dut.l().array()) * w.array()).matrix();
    EXPECT_NEAR(dut(w), dut.a() * dut.sklar(u) + dut.b(), 1e-10);
    // n-increasing.
    AttributeVector lo(n), hi(n);
    for (int i = 0; i < n; ++i) {
      double a = uniform(rng, 0.0, 1.0), b = uniform(rng, 0.0, 1.0);
      if (a > b) std::swap(a, b);
      lo[i] = a;
      hi[i] = b;
    }
    EXPECT_GE(h_volume([&](const AttributeVector& x) { return dut(x); }, lo, hi), -1e-12) << "H-volume of C1";
    // Gradient: non-negative everywhere (faces included), central differences inside.
    AttributeVector any(n);
    for (int i = 0; i < n; ++i) any[i] = uniform_int(rng, 0, 3) == 0 ? 0.0 : uniform(rng, 0.0, 1.0);
    const AttributeVector g_any = dut.gradient(any);
    for (int i = 0; i < n; ++i) {
      EXPECT_TRUE(std::isfinite(g_any[i]));
      EXPECT_GE(g_any[i], 0.0);
    }
    const AttributeVector g = dut.gradient(w);
    for (int k = 0; k < n; ++k) {
      AttributeVector plus = w, minus = w;
      plus[k] += 1e-6;
      minus[k] -= 1e-6;
      const double fd = (dut(plus) - dut(minus)) / 2e-6;
      EXPECT_NEAR(g[k], fd, 2e-6 * (1.0 + std::abs(fd))) << "∂C1/∂w_" << k + 1;
    }
  });
}

TEST_P(FamilyProperties, GoalWeightsAreDerivativesOfTheGoal) {
  // (43), (46): ρ = −ln C1(e^{−v}) and c_k = ∂ρ/∂v_k, against central differences in v.
  for_each_draw(GetParam(), 2, 150, [](const UtilityCopula& dut, const Draw&, std::mt19937& rng) {
    const int n = dut.dimension();
    AttributeVector v(n);
    for (int i = 0; i < n; ++i) v[i] = uniform(rng, 0.01, 4.0);
    AttributeVector weights;
    const double rho = dut.goal_and_weights(v, &weights);
    const AttributeVector w = (-v.array()).exp().matrix();
    EXPECT_NEAR(rho, -std::log(dut(w)), 1e-12 * (1.0 + rho));
    for (int k = 0; k < n; ++k) {
      AttributeVector plus = v, minus = v;
      plus[k] += 1e-6;
      minus[k] -= 1e-6;
      const double fd = (dut.goal(plus) - dut.goal(minus)) / 2e-6;
      EXPECT_NEAR(weights[k], fd, 2e-6 * (1.0 + std::abs(fd))) << "c_" << k + 1;
      EXPECT_GE(weights[k], 0.0);
    }
  });
}

TEST_P(FamilyProperties, GoalLevelBoundImpliesEveryObjectiveBound) {
  // (42): v_j ≤ ε_j(C1) always; (44): ρ ≤ ε implies v_j ≤ ε_j for every j (Definition 4).
  int accomplished = 0;
  for_each_draw(GetParam(), 3, 60, [&](const UtilityCopula& dut, const Draw&, std::mt19937& rng) {
    const int n = dut.dimension();
    AttributeVector eps_j(n);
    for (int j = 0; j < n; ++j) eps_j[j] = uniform(rng, 0.02, 3.0);
    const double eps = dut.epsilon(eps_j);
    EXPECT_GE(eps, 0.0);
    for (int s = 0; s < 200; ++s) {
      AttributeVector v(n);
      const int big = uniform_int(rng, 0, n - 1);
      for (int j = 0; j < n; ++j) v[j] = uniform(rng, 0.0, (j == big ? 2.5 : 0.3) * eps_j[j]);
      const double c1 = dut((-v.array()).exp().matrix());
      const AttributeVector bounds = dut.objective_bounds(c1);
      for (int j = 0; j < n; ++j) EXPECT_LE(v[j], bounds[j] * (1.0 + 1e-9) + 1e-12) << "(42) j = " << j + 1;
      if (dut.goal(v) <= eps) {
        ++accomplished;
        for (int j = 0; j < n; ++j) EXPECT_LE(v[j], eps_j[j]) << "(44) j = " << j + 1;
      }
    }
  });
  EXPECT_GT(accomplished, 900) << "the implication (44) was hardly exercised";
}

TEST_P(FamilyProperties, UnderflowingWeightsStayFiniteAndNonNegative) {
  // SPEC §5.3: for large v, w = e^{−v} underflows. The goal must stay finite (C1 ≥ a·(C(l) − C(l)) with
  // every other u_i ≥ l_i) or +∞, never NaN, and the weights finite and ≥ 0.
  const std::vector<double> extremes{0.0, 1e-300, 1.0, 700.0, 708.5, 745.2, 800.0, 1e6, 1e300, kInf};
  for_each_draw(GetParam(), 4, 100, [&](const UtilityCopula& dut, const Draw&, std::mt19937& rng) {
    const int n = dut.dimension();
    AttributeVector v(n);
    for (int i = 0; i < n; ++i) {
      v[i] = extremes[static_cast<size_t>(uniform_int(rng, 0, static_cast<int>(extremes.size()) - 1))];
    }
    AttributeVector weights;
    const double rho = dut.goal_and_weights(v, &weights);
    EXPECT_FALSE(std::isnan(rho));
    EXPECT_GE(rho, -4.0 * std::numeric_limits<double>::epsilon());  // C1 may round an ulp above 1
    // With every l_i > 0 and one w_i clearly positive, C1 > 0: ρ is finite.
    if ((dut.l().array() > 0.0).all() && (v.array() < 700.0).any()) {
      EXPECT_TRUE(std::isfinite(rho));
    }
    for (int k = 0; k < n; ++k) {
      EXPECT_TRUE(std::isfinite(weights[k])) << "c_" << k + 1;
      EXPECT_GE(weights[k], 0.0) << "c_" << k + 1;
    }
  });
}

std::string family_name(const ::testing::TestParamInfo<std::string>& param) { return param.param; }

INSTANTIATE_TEST_SUITE_P(Copula, FamilyProperties, ::testing::ValuesIn(generator_families()), family_name);

}  // namespace
}  // namespace copulacov
