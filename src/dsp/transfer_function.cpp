#include "wtsim/dsp/transfer_function.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace wtsim::dsp {
namespace {

// A sum whose magnitude is at the rounding level of its terms is an exact cancellation in the
// algebra (for example 1 - cP + cP in the suppressor loop); keep it an exact zero so that poles
// at the origin do not turn into a ring of spurious roots of size eps^(1/n).
constexpr double kCancellation = 16.0 * std::numeric_limits<double>::epsilon();

Poly add_scaled(const Poly& a, const Poly& b, double sign) {
  Poly r(std::max(a.size(), b.size()), 0.0);
  for (std::size_t i = 0; i < r.size(); ++i) {
    const double x = i < a.size() ? a[i] : 0.0;
    const double y = i < b.size() ? sign * b[i] : 0.0;
    const double s = x + y;
    r[i] = std::abs(s) <= kCancellation * (std::abs(x) + std::abs(y)) ? 0.0 : s;
  }
  return poly_trim(r);
}

void require_finite(const Poly& p, const char* what) {
  if (p.empty()) throw std::invalid_argument(std::string(what) + " polynomial is empty");
  for (double c : p) {
    if (!std::isfinite(c)) {
      throw std::invalid_argument(std::string(what) + " polynomial has a non-finite coefficient");
    }
  }
}

}  // namespace

Poly poly_add(const Poly& a, const Poly& b) {
  return add_scaled(a, b, 1.0);
}
Poly poly_sub(const Poly& a, const Poly& b) {
  return add_scaled(a, b, -1.0);
}

Poly poly_mul(const Poly& a, const Poly& b) {
  if (a.empty() || b.empty()) return {0.0};
  Poly r(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t j = 0; j < b.size(); ++j) r[i + j] += a[i] * b[j];
  }
  return poly_trim(r);
}

Poly poly_scale(const Poly& a, double k) {
  Poly r(a);
  for (double& c : r) c *= k;
  return poly_trim(r);
}

Poly poly_trim(const Poly& a) {
  Poly r(a);
  while (r.size() > 1 && r.back() == 0.0) r.pop_back();
  if (r.empty()) r.push_back(0.0);
  return r;
}

std::complex<double> poly_eval(const Poly& a, std::complex<double> z_inv) {
  std::complex<double> acc = 0.0;  // Horner in z^-1
  for (auto it = a.rbegin(); it != a.rend(); ++it) acc = acc * z_inv + *it;
  return acc;
}

std::vector<std::complex<double>> poly_roots_in_z(const Poly& a, std::size_t order) {
  const Poly p = poly_trim(a);
  if (p[0] == 0.0) throw std::invalid_argument("poly_roots_in_z: leading coefficient is zero");
  const std::size_t degree = p.size() - 1;
  if (order < degree) throw std::invalid_argument("poly_roots_in_z: order below degree");
  std::vector<std::complex<double>> roots;
  roots.reserve(order);
  if (degree > 0) {
    // Companion matrix of z^L + (c1/c0) z^(L-1) + ... + cL/c0.
    const auto n = static_cast<Eigen::Index>(degree);
    Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(n, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      companion(0, j) = -p[static_cast<std::size_t>(j) + 1] / p[0];
    }
    for (Eigen::Index i = 1; i < n; ++i) companion(i, i - 1) = 1.0;
    Eigen::EigenSolver<Eigen::MatrixXd> solver(companion, /*computeEigenvectors=*/false);
    if (solver.info() != Eigen::Success) {
      throw std::runtime_error("poly_roots_in_z: eigenvalue computation did not converge");
    }
    for (Eigen::Index i = 0; i < n; ++i) roots.push_back(solver.eigenvalues()(i));
  }
  roots.resize(order, std::complex<double>(0.0, 0.0));
  return roots;
}

TransferFunction::TransferFunction(double gain) : TransferFunction(Poly{gain}, Poly{1.0}) {}

TransferFunction::TransferFunction(const Poly& num, const Poly& den) {
  require_finite(num, "numerator");
  require_finite(den, "denominator");
  if (den[0] == 0.0) {
    throw std::invalid_argument("denominator has a zero leading coefficient (non-causal)");
  }
  const double d0 = den[0];
  num_ = poly_scale(num, 1.0 / d0);
  den_ = poly_scale(den, 1.0 / d0);
}

std::size_t TransferFunction::order() const {
  return std::max(num_.size(), den_.size()) - 1;
}

std::vector<std::complex<double>> TransferFunction::poles() const {
  return poly_roots_in_z(den_, order());
}

double TransferFunction::max_pole_modulus() const {
  double m = 0.0;
  for (const auto& p : poles()) m = std::max(m, std::abs(p));
  return m;
}

bool TransferFunction::is_stable() const {
  return max_pole_modulus() < 1.0;
}

double TransferFunction::dc_gain() const {
  double n = 0.0, d = 0.0;
  for (double c : num_) n += c;
  for (double c : den_) d += c;
  if (d == 0.0)
    return n >= 0.0 ? std::numeric_limits<double>::infinity()
                    : -std::numeric_limits<double>::infinity();
  return n / d;
}

std::complex<double> TransferFunction::evaluate_at_z(std::complex<double> z) const {
  const std::complex<double> z_inv = 1.0 / z;
  return poly_eval(num_, z_inv) / poly_eval(den_, z_inv);
}

std::complex<double> TransferFunction::frequency_response(double omega_t) const {
  const std::complex<double> z_inv = std::polar(1.0, -omega_t);
  return poly_eval(num_, z_inv) / poly_eval(den_, z_inv);
}

std::string TransferFunction::to_string() const {
  auto side = [](const Poly& p) {
    std::ostringstream os;
    os.precision(6);
    bool first = true;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p[i] == 0.0 && p.size() > 1) continue;
      if (!first) os << (p[i] < 0 ? " - " : " + ");
      os << (first ? p[i] : std::abs(p[i]));
      if (i > 0) os << " z^-" << i;
      first = false;
    }
    return os.str();
  };
  return "(" + side(num_) + ") / (" + side(den_) + ")";
}

TransferFunction series(const TransferFunction& a, const TransferFunction& b) {
  return {poly_mul(a.num(), b.num()), poly_mul(a.den(), b.den())};
}

TransferFunction parallel(const TransferFunction& a, const TransferFunction& b) {
  return {poly_add(poly_mul(a.num(), b.den()), poly_mul(b.num(), a.den())),
          poly_mul(a.den(), b.den())};
}

TransferFunction feedback(const TransferFunction& g, const TransferFunction& k) {
  // g/(1+gk) = gn kd / (gd kd + gn kn)
  return {poly_mul(g.num(), k.den()),
          poly_add(poly_mul(g.den(), k.den()), poly_mul(g.num(), k.num()))};
}

double relative_mismatch(const TransferFunction& a, const TransferFunction& b) {
  const Poly lhs = poly_mul(a.num(), b.den());
  const Poly rhs = poly_mul(b.num(), a.den());
  double scale = 0.0, diff = 0.0;
  for (std::size_t i = 0; i < std::max(lhs.size(), rhs.size()); ++i) {
    const double x = i < lhs.size() ? lhs[i] : 0.0;
    const double y = i < rhs.size() ? rhs[i] : 0.0;
    scale = std::max({scale, std::abs(x), std::abs(y)});
    diff = std::max(diff, std::abs(x - y));
  }
  return scale == 0.0 ? 0.0 : diff / scale;
}

}  // namespace wtsim::dsp
