#include "wtsim/model/aero.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace wtsim::model {

double cp_analytic(double tsr, double pitch_deg) noexcept {
  constexpr double c1 = 0.5176, c2 = 116.0, c3 = 0.4, c4 = 5.0, c5 = 21.0, c6 = 0.0068;
  if (!(tsr > 0.0)) return 0.0;
  const double b = pitch_deg;
  const double inv_li = 1.0 / (tsr + 0.08 * b) - 0.035 / (b * b * b + 1.0);
  const double cp = c1 * (c2 * inv_li - c3 * b - c4) * std::exp(-c5 * inv_li) + c6 * tsr;
  return cp > 0.0 ? cp : 0.0;
}

namespace {

// Index i with axis[i] <= x < axis[i+1] (clamped) and the fraction.
std::pair<std::size_t, double> locate(const std::vector<double>& axis, double x) noexcept {
  if (axis.size() == 1 || x <= axis.front()) return {0, 0.0};
  if (x >= axis.back()) return {axis.size() - 2, 1.0};
  const auto it = std::upper_bound(axis.begin(), axis.end(), x);
  const auto i = static_cast<std::size_t>(it - axis.begin()) - 1;
  return {i, (x - axis[i]) / (axis[i + 1] - axis[i])};
}

}  // namespace

double CpTable::eval(double tsr_value, double pitch) const noexcept {
  const auto [i, fi] = locate(tsr, tsr_value);
  const auto [j, fj] = locate(pitch_deg, pitch);
  const std::size_t nc = pitch_deg.size();
  const std::size_t i1 = std::min(i + 1, tsr.size() - 1), j1 = std::min(j + 1, nc - 1);
  const double v = (1 - fi) * ((1 - fj) * cp[i * nc + j] + fj * cp[i * nc + j1]) +
                   fi * ((1 - fj) * cp[i1 * nc + j] + fj * cp[i1 * nc + j1]);
  return v > 0.0 ? v : 0.0;
}

CpTable parse_rosco_cp_table(const std::string& text, const std::string& name) {
  struct Row {
    std::vector<double> v;
    int line;
  };
  // The sections in file order, found by a phrase of their '#' header line.
  enum Section { kPitch, kTsr, kWind, kCp, kCt, kCq, kSections };
  static constexpr const char* kHeaders[kSections] = {"pitch angle vector", "tsr vector",
                                                      "wind speed vector",  "power coefficient",
                                                      "thrust coefficient", "torque coef"};
  std::array<std::vector<Row>, kSections> rows_of;
  int sec = -1;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  auto fail = [&](int at, const std::string& why) -> void {
    throw std::runtime_error(name + ":" + std::to_string(at) + ": " + why);
  };
  while (std::getline(in, line)) {
    ++n;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos) continue;
    if (line[first] == '#') {
      std::string h = line;
      std::transform(h.begin(), h.end(), h.begin(), ::tolower);
      for (int k = 0; k < kSections; ++k) {
        if (h.find(kHeaders[k]) != std::string::npos) sec = k;
      }
      continue;
    }
    Row row{{}, n};
    std::istringstream ls(line);
    std::string tok;
    while (ls >> tok) {
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end != '\0' || !std::isfinite(v)) {
        fail(n, "expected a finite number, found '" + tok + "'");
      }
      row.v.push_back(v);
    }
    if (sec < 0) fail(n, "numbers before the '# Pitch angle vector' header");
    rows_of[static_cast<std::size_t>(sec)].push_back(row);
  }
  const auto& pitch = rows_of[kPitch];
  const auto& tsr = rows_of[kTsr];
  const auto& wind = rows_of[kWind];
  auto vector_of = [&](const std::vector<Row>& rows, const char* what) {
    if (rows.size() != 1) {
      fail(rows.empty() ? n : rows[1].line,
           std::string("expected the ") + what + " on one line after its header");
    }
    for (std::size_t i = 1; i < rows[0].v.size(); ++i) {
      if (!(rows[0].v[i] > rows[0].v[i - 1])) {
        fail(rows[0].line, std::string("the ") + what + " must be strictly increasing");
      }
    }
    return rows[0].v;
  };
  CpTable t;
  t.pitch_deg = vector_of(pitch, "pitch angle vector");
  t.tsr = vector_of(tsr, "TSR vector");
  if (wind.size() != 1 || wind[0].v.empty()) fail(n, "expected a wind speed vector line");
  auto matrix = [&](const std::vector<Row>& rows, const char* what, bool required) {
    std::vector<double> m;
    if (rows.empty()) {
      if (required) fail(n, std::string("no ") + what + " matrix");
      return m;
    }
    if (rows.size() != t.tsr.size()) {
      fail(rows.back().line, std::string("the ") + what + " matrix has " +
                                 std::to_string(rows.size()) + " rows, the TSR vector " +
                                 std::to_string(t.tsr.size()) + " entries");
    }
    for (const Row& r : rows) {
      if (r.v.size() != t.pitch_deg.size()) {
        fail(r.line, std::string("a ") + what + " row has " + std::to_string(r.v.size()) +
                         " values, the pitch vector " + std::to_string(t.pitch_deg.size()));
      }
      m.insert(m.end(), r.v.begin(), r.v.end());
    }
    return m;
  };
  t.cp = matrix(rows_of[kCp], "power coefficient", true);
  matrix(rows_of[kCt], "thrust coefficient", false);
  matrix(rows_of[kCq], "torque coefficient", false);
  return t;
}

CpTable read_rosco_cp_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the Cp table file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_rosco_cp_table(ss.str(), path);
}

PowerCoefficient::PowerCoefficient() = default;
PowerCoefficient::PowerCoefficient(CpTable table) : table_(std::move(table)) {}

std::pair<double, double> PowerCoefficient::maximum(double pitch_deg) const {
  double best = -1.0, at = 0.0;
  const double lo = tabulated() ? table_.tsr.front() : 0.5;
  const double hi = tabulated() ? table_.tsr.back() : 20.0;
  for (int i = 0; i <= 20000; ++i) {
    const double l = lo + (hi - lo) * i / 20000.0;
    const double c = (*this)(l, pitch_deg);
    if (c > best) {
      best = c;
      at = l;
    }
  }
  return {best, at};
}

}  // namespace wtsim::model
