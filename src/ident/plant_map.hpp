#pragma once
// Internal to wtsim_ident: the one place of mapping (2) of identify.hpp, (c0, c1, g) ->
// (lambda0, J_s, b), and of its delta method, shared by the batch estimate (identify.cpp) and the
// recursive one (recursive.cpp). Fixed-size Eigen only: no allocation, no exception (real-time
// safe).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace wtsim::ident::detail {

struct Physical {
  double lambda = 0.0, inertia = 0.0, friction = 0.0;
};

// (2): (c0, c1, g) -> (lambda0, J_s, b). False when the coefficients are not a plant.
inline bool to_physical(const Eigen::Vector3d& th, double period, Physical& out) noexcept {
  const double c0 = th(0), c1 = th(1), g = th(2);
  const double s = c0 + c1;
  if (!(s > 0.0) || !(1.0 + g > 0.0)) return false;
  const double a = c0 / s;
  if (!(1.0 + a * g > 0.0)) return false;
  // h(g) = g / log(1 + g) and R(a, g) = log(1 + a g) / log(1 + g), by their series near g = 0.
  const bool small = std::abs(g) < 1e-8;
  const double h = small ? 1.0 + g / 2.0 - g * g / 12.0 : g / std::log1p(g);
  const double r = small ? a * (1.0 + (1.0 - a) * g / 2.0) : std::log1p(a * g) / std::log1p(g);
  out.friction = -g / s;
  out.inertia = period * h / s;
  out.lambda = 1.0 - r;
  return std::isfinite(out.lambda) && std::isfinite(out.inertia) && std::isfinite(out.friction);
}

// Covariance of (lambda0, J_s, b) by the delta method, cov = jac cth jac', from the coefficients'
// covariance cth (3x3; g's row and column zero when p = 2, the model without the friction
// column). The Jacobian of (2) by central differences over the first p coefficients, steps a
// thousandth of each coefficient's standard error (1e-8 of the coefficient when that is 0).
// False when a step leaves the plants.
inline bool physical_covariance(const Eigen::Vector3d& theta, const Eigen::Matrix3d& cth, int p,
                                double period, Eigen::Matrix3d& cov,
                                Eigen::Matrix3d& jac) noexcept {
  jac.setZero();
  for (int i = 0; i < p; ++i) {
    const double se = std::sqrt(std::max(cth(i, i), 0.0));
    const double h = se > 0.0 ? 1e-3 * se : 1e-8 * std::max(std::abs(theta(i)), 1e-12);
    Eigen::Vector3d up = theta, dn = theta;
    up(i) += h;
    dn(i) -= h;
    Physical pu, pd;
    if (!to_physical(up, period, pu) || !to_physical(dn, period, pd)) return false;
    jac(0, i) = (pu.lambda - pd.lambda) / (2.0 * h);
    jac(1, i) = (pu.inertia - pd.inertia) / (2.0 * h);
    jac(2, i) = (pu.friction - pd.friction) / (2.0 * h);
  }
  cov = jac * cth * jac.transpose();
  return true;
}

}  // namespace wtsim::ident::detail
