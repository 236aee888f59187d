#pragma once
// Rotor aerodynamics: T_a = 0.5 rho pi R^2 v^3 Cp(lambda, beta) / omega_rotor (paper eq. 1),
// lambda = omega_rotor R / v. Cp from the analytic form of the theory note or a tabulated
// ROSCO Cp_Ct_Cq surface (bilinear in TSR and pitch). Evaluation is real-time safe.

#include <string>
#include <vector>

namespace wtsim::model {

// Cp = c1 (c2/lambda_i - c3 beta - c4) e^(-c5/lambda_i) + c6 lambda,
// 1/lambda_i = 1/(lambda + 0.08 beta) - 0.035/(beta^3 + 1), beta in degrees, clamped at 0.
double cp_analytic(double tsr, double pitch_deg) noexcept;

// A Cp(lambda, beta) table as in ROSCO's Cp_Ct_Cq.*.txt.
struct CpTable {
  std::vector<double> pitch_deg;  // columns, increasing
  std::vector<double> tsr;        // rows, increasing
  std::vector<double> cp;         // row-major, tsr.size() x pitch_deg.size()
  // Bilinear interpolation, clamped to the table's edges; Cp >= 0.
  double eval(double tsr_value, double pitch) const noexcept;
};

// Reads a ROSCO Cp_Ct_Cq text file. Throws std::runtime_error naming the file and line on a
// malformed or inconsistent file (vector lengths, matrix shape, non-monotonic axes, NaN).
CpTable read_rosco_cp_table(const std::string& path);
CpTable parse_rosco_cp_table(const std::string& text, const std::string& name);

class PowerCoefficient {
 public:
  PowerCoefficient();  // analytic
  explicit PowerCoefficient(CpTable table);
  double operator()(double tsr, double pitch_deg) const noexcept {
    return table_.tsr.empty() ? cp_analytic(tsr, pitch_deg) : table_.eval(tsr, pitch_deg);
  }
  bool tabulated() const { return !table_.tsr.empty(); }
  // The maximum over tsr (fine scan) at this pitch: {cp_max, tsr_opt}.
  std::pair<double, double> maximum(double pitch_deg) const;

 private:
  CpTable table_;
};

}  // namespace wtsim::model
