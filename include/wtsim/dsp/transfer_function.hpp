#pragma once
// Transfer functions in the backward-shift operator z^-1: the design form of every filter and
// closed loop in wtsim. Not real-time safe (allocates); turned once into an IirFilter.

#include <complex>
#include <string>
#include <vector>

namespace wtsim::dsp {

// Coefficients c[0] + c[1] z^-1 + ... + c[N] z^-N.
using Poly = std::vector<double>;

Poly poly_add(const Poly& a, const Poly& b);
Poly poly_sub(const Poly& a, const Poly& b);
Poly poly_mul(const Poly& a, const Poly& b);
Poly poly_scale(const Poly& a, double k);
// Removes trailing zero coefficients (keeps at least one coefficient).
Poly poly_trim(const Poly& a);
// Evaluates the polynomial at the complex value of z^-1.
std::complex<double> poly_eval(const Poly& a, std::complex<double> z_inv);
// Roots in z of z^order * a(z^-1), order >= a.size()-1: the roots of c[0] z^L + ... + c[L]
// (companion-matrix eigenvalues, Eigen) and order-L roots at z = 0.
std::vector<std::complex<double>> poly_roots_in_z(const Poly& a, std::size_t order);

class TransferFunction {
 public:
  // A static gain.
  explicit TransferFunction(double gain = 1.0);
  // num(z^-1) / den(z^-1); den[0] must be non-zero (causal), all coefficients finite.
  // The result is normalised to den[0] = 1. Throws std::invalid_argument otherwise.
  TransferFunction(const Poly& num, const Poly& den);

  const Poly& num() const { return num_; }
  const Poly& den() const { return den_; }
  // max(deg num, deg den) in z^-1: the number of states of a realisation.
  std::size_t order() const;

  std::vector<std::complex<double>> poles() const;
  double max_pole_modulus() const;
  // All poles strictly inside the unit circle.
  bool is_stable() const;
  // H(1): +-inf when den(1) = 0.
  double dc_gain() const;
  // H(e^{j w T}) for the normalised angular frequency wT (rad per sample).
  std::complex<double> frequency_response(double omega_t) const;
  std::complex<double> evaluate_at_z(std::complex<double> z) const;

  std::string to_string() const;

 private:
  Poly num_;
  Poly den_;
};

// a * b: the two systems in series.
TransferFunction series(const TransferFunction& a, const TransferFunction& b);
// a + b: the two systems in parallel, outputs summed.
TransferFunction parallel(const TransferFunction& a, const TransferFunction& b);
// g / (1 + g k): forward path g with negative feedback through k.
TransferFunction feedback(const TransferFunction& g, const TransferFunction& k);
// Largest coefficient of a.num*b.den - b.num*a.den relative to the size of the products: zero
// (to rounding) when a and b are the same rational function, whatever their common factors.
double relative_mismatch(const TransferFunction& a, const TransferFunction& b);

}  // namespace wtsim::dsp
