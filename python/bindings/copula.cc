// Bindings of the utility copula (SPEC §1, eqs. 12–16, 39–44).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "copulacov/copula.hpp"
#include "copulacov/errors.hpp"

namespace py = pybind11;

namespace copulacov::python {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// Applies `f` to each row of an (n,) or (m, n) array; `f` returns a scalar or an n-vector.
template <class F>
py::array rowwise_scalar(const UtilityCopula& c, const Array& x, const char* name, F f) {
  const int n = c.dimension();
  if (x.ndim() == 1 && x.shape(0) == n) {
    AttributeVector row = Eigen::Map<const Eigen::VectorXd>(x.data(), n);
    return py::array(py::cast(f(row)));
  }
  if (x.ndim() == 2 && x.shape(1) == n) {
    Array out(x.shape(0));
    auto o = out.mutable_unchecked<1>();
    for (py::ssize_t r = 0; r < x.shape(0); ++r) {
      AttributeVector row = Eigen::Map<const Eigen::VectorXd>(x.data(r, 0), n);
      o(r) = f(row);
    }
    return std::move(out);
  }
  throw InputError(std::string(name) + ": expected an array of shape (" + std::to_string(n) + ",) or (m, " +
                   std::to_string(n) + ")");
}

template <class F>
py::array rowwise_vector(const UtilityCopula& c, const Array& x, const char* name, F f) {
  const int n = c.dimension();
  if (x.ndim() == 1 && x.shape(0) == n) {
    AttributeVector row = Eigen::Map<const Eigen::VectorXd>(x.data(), n);
    const AttributeVector y = f(row);
    Array out(n);
    std::copy(y.data(), y.data() + n, out.mutable_data());
    return std::move(out);
  }
  if (x.ndim() == 2 && x.shape(1) == n) {
    Array out({x.shape(0), static_cast<py::ssize_t>(n)});
    for (py::ssize_t r = 0; r < x.shape(0); ++r) {
      AttributeVector row = Eigen::Map<const Eigen::VectorXd>(x.data(r, 0), n);
      const AttributeVector y = f(row);
      std::copy(y.data(), y.data() + n, out.mutable_data(r, 0));
    }
    return std::move(out);
  }
  throw InputError(std::string(name) + ": expected an array of shape (" + std::to_string(n) + ",) or (m, " +
                   std::to_string(n) + ")");
}

AttributeVector to_attributes(const std::vector<double>& v) {
  if (v.empty() || v.size() > static_cast<size_t>(kMaxAttributes)) {
    throw InputError("indifference: need 1 to " + std::to_string(kMaxAttributes) + " probabilities, got " +
                     std::to_string(v.size()));
  }
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace

void bind_copula(py::module_& m) {
  py::class_<UtilityCopula>(m, "UtilityCopula", R"doc(
Class-1 multiattribute utility copula C1 (eqs. 12-14) of an Archimedean copula (Frank, eq. 15, by default),
with a and l solved from the indifference probabilities U by eq. (16) (SPEC [R1]).

UtilityCopula(indifference, delta, family="frank"): raises ScenarioError (a ValueError) when (16) has no
solution (some U_i outside [0, 1) or sum(U) >= n - 1) or delta is out of range for the family.
Methods accept one attribute vector of shape (n,) or a batch of shape (m, n).)doc")
      .def(py::init([](const std::vector<double>& indifference, double delta, const std::string& family) {
             const AttributeVector u = to_attributes(indifference);
             return UtilityCopula(u, make_generator(family, delta, static_cast<int>(u.size())));
           }),
           py::arg("indifference"), py::arg("delta"), py::arg("family") = "frank")
      .def_property_readonly("a", &UtilityCopula::a, "a = 1/(1 - C(l)) (eq. 14)")
      .def_property_readonly("b", &UtilityCopula::b, "b = 1 - a (eq. 14)")
      .def_property_readonly(
          "l", [](const UtilityCopula& c) { return Eigen::VectorXd(c.l()); }, "l_i of eq. (16)")
      .def_property_readonly(
          "indifference", [](const UtilityCopula& c) { return Eigen::VectorXd(c.indifference()); },
          "indifference probabilities U_i")
      .def_property_readonly("dimension", &UtilityCopula::dimension, "number of attributes n")
      .def_property_readonly(
          "family", [](const UtilityCopula& c) { return c.generator().family(); }, "generator family")
      .def_property_readonly(
          "delta", [](const UtilityCopula& c) { return c.generator().parameter(); }, "generator parameter")
      .def(
          "__call__",
          [](const UtilityCopula& c, const Array& w) {
            return rowwise_scalar(c, w, "w", [&](const AttributeVector& x) { return c(x); });
          },
          py::arg("w"), "C1(w) (eq. 12), evaluated as a·(C(u) − C(l)).")
      .def(
          "sklar",
          [](const UtilityCopula& c, const Array& u) {
            return rowwise_scalar(c, u, "u", [&](const AttributeVector& x) { return c.sklar(x); });
          },
          py::arg("u"), "Sklar copula C(u) = ψ⁻¹(∏ ψ(u_i)).")
      .def(
          "gradient",
          [](const UtilityCopula& c, const Array& w) {
            return rowwise_vector(c, w, "w", [&](const AttributeVector& x) { return c.gradient(x); });
          },
          py::arg("w"), "∂C1/∂w_k.")
      .def(
          "goal",
          [](const UtilityCopula& c, const Array& v) {
            return rowwise_scalar(c, v, "v", [&](const AttributeVector& x) { return c.goal(x); });
          },
          py::arg("v"), "Goal function ρ = −ln C1(e^{−v}) (eqs. 39, 43).")
      .def(
          "goal_weights",
          [](const UtilityCopula& c, const Array& v) {
            return rowwise_vector(c, v, "v", [&](const AttributeVector& x) { return c.goal_weights(x); });
          },
          py::arg("v"), "Weights c_k = ∂ρ/∂v_k of the modified gradient (46).")
      .def(
          "objective_bounds", [](const UtilityCopula& c, double c1) { return Eigen::VectorXd(c.objective_bounds(c1)); },
          py::arg("c1"), "Per-objective bounds ε_j of (42) for C1 = c1 (inf where vacuous).")
      .def(
          "epsilon",
          [](const UtilityCopula& c, const std::vector<double>& eps) { return c.epsilon(to_attributes(eps)); },
          py::arg("eps_per_objective"), "Goal level ε of (44): ρ ≤ ε implies v_j ≤ ε_j for every objective j.")
      .def("__repr__", [](const UtilityCopula& c) {
        std::string s = "UtilityCopula(indifference=[";
        for (int i = 0; i < c.dimension(); ++i) s += (i ? ", " : "") + std::to_string(c.indifference()[i]);
        return s + "], delta=" + std::to_string(c.generator().parameter()) + ", family='" + c.generator().family() +
               "', a=" + std::to_string(c.a()) + ")";
      });
}

}  // namespace copulacov::python
