#include "wtsim/model/wind.hpp"

#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <complex>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "wtsim/model/random.hpp"

namespace wtsim::model {
namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the wind file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

[[noreturn]] void fail_at(const std::string& name, int line, const std::string& why) {
  throw std::runtime_error(name + ":" + std::to_string(line) + ": " + why);
}

bool parse_numbers(const std::string& line, std::vector<double>& out, char sep) {
  out.clear();
  std::string s = line;
  if (sep != ' ') std::replace(s.begin(), s.end(), sep, ' ');
  std::istringstream ls(s);
  std::string tok;
  while (ls >> tok) {
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0') return false;
    out.push_back(v);
  }
  return true;
}

void check_series(const TimeSeries& s, const std::string& name, const std::vector<int>& lines) {
  if (s.t.size() < 2) throw std::runtime_error(name + ": needs at least two data lines");
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    if (!std::isfinite(s.t[i]) || !std::isfinite(s.v[i])) fail_at(name, lines[i], "not finite");
    if (s.v[i] < 0.0) fail_at(name, lines[i], "negative wind speed");
    if (i > 0 && !(s.t[i] > s.t[i - 1])) fail_at(name, lines[i], "time must increase");
  }
}

}  // namespace

double kaimal_psd(double f_hz, double sigma, double length_scale_m, double mean_mps) {
  const double lv = length_scale_m / mean_mps;
  return 4.0 * sigma * sigma * lv / std::pow(1.0 + 6.0 * f_hz * lv, 5.0 / 3.0);
}

double kaimal_length_scale(double hub_height_m) {
  const double lambda = hub_height_m < 60.0 ? 0.7 * hub_height_m : 42.0;
  return 8.1 * lambda;
}

double iec_ntm_sigma(char turbulence_class, double mean_mps) {
  double iref = 0.0;
  switch (turbulence_class) {
    case 'A':
      iref = 0.16;
      break;
    case 'B':
      iref = 0.14;
      break;
    case 'C':
      iref = 0.12;
      break;
    default:
      throw std::invalid_argument(std::string("turbulence class '") + turbulence_class +
                                  "': expected A, B or C");
  }
  return iref * (0.75 * mean_mps + 5.6);
}

std::vector<double> kaimal_series(std::size_t n, double dt, double mean_mps, double sigma,
                                  double length_scale_m, std::uint64_t seed) {
  if (n < 4) throw std::invalid_argument("kaimal_series: too few samples");
  // A power of two: kissfft is O(n^2) on large prime factors. The series is periodic in n dt.
  std::size_t pow2 = 4;
  while (pow2 < n) pow2 *= 2;
  n = pow2;
  std::mt19937_64 rng(seed);
  const double df = 1.0 / (static_cast<double>(n) * dt);
  std::vector<std::complex<double>> spec(n, 0.0);
  for (std::size_t m = 1; m <= n / 2; ++m) {
    const double f = static_cast<double>(m) * df;
    const double amp = std::sqrt(2.0 * kaimal_psd(f, sigma, length_scale_m, mean_mps) * df);
    // Uniform phase in [0, 2 pi), the same on every platform.
    const double u = uniform01(rng);
    const std::complex<double> c = std::polar(amp / 2.0, 2.0 * std::numbers::pi * u);
    spec[m] = c;
    if (m != n / 2) spec[n - m] = std::conj(c);
  }
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> x;
  fft.inv(x, spec);  // includes 1/n
  std::vector<double> v(n);
  double mean = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    v[i] = x[i].real() * static_cast<double>(n);
    mean += v[i];
  }
  mean /= static_cast<double>(n);
  double var = 0.0;
  for (double& s : v) {
    s -= mean;
    var += s * s;
  }
  const double scale = sigma / std::sqrt(var / static_cast<double>(n));
  for (double& s : v) s = std::max(0.0, mean_mps + s * scale);
  return v;
}

TimeSeries parse_openfast_wind(const std::string& text, const std::string& name) {
  TimeSeries s;
  std::vector<int> lines;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  std::vector<double> cols;
  while (std::getline(in, line)) {
    ++n;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos) continue;
    if (line[first] == '!' || line[first] == '#' || line[first] == '%') continue;
    if (!parse_numbers(line, cols, ' ')) fail_at(name, n, "expected numbers");
    if (cols.size() != 8 && cols.size() != 9) {
      fail_at(name, n,
              "expected 8 or 9 columns (time, speed, direction, vertical speed, "
              "horizontal shear, power-law shear, linear shear, gust[, upflow]), found " +
                  std::to_string(cols.size()));
    }
    s.t.push_back(cols[0]);
    s.v.push_back(cols[1] + cols[7]);
    lines.push_back(n);
  }
  check_series(s, name, lines);
  return s;
}

TimeSeries parse_wind_csv(const std::string& text, const std::string& name) {
  TimeSeries s;
  std::vector<int> lines;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  bool first_data = true;
  std::vector<double> cols;
  while (std::getline(in, line)) {
    ++n;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    if (!parse_numbers(line, cols, ',')) {
      if (first_data) {  // a header line
        first_data = false;
        continue;
      }
      fail_at(name, n, "expected two numbers: time_s,speed_mps");
    }
    first_data = false;
    if (cols.size() != 2) fail_at(name, n, "expected two columns: time_s,speed_mps");
    s.t.push_back(cols[0]);
    s.v.push_back(cols[1]);
    lines.push_back(n);
  }
  check_series(s, name, lines);
  return s;
}

Wind Wind::build(const WindConfig& c, double duration_s) {
  Wind w;
  w.c_ = c;
  using K = WindConfig::Kind;
  if (c.kind == K::kKaimal) {
    w.sigma_ = c.turbulence_intensity > 0.0 ? c.turbulence_intensity * c.mean_mps
                                            : iec_ntm_sigma(c.turbulence_class, c.mean_mps);
    w.dt_ = c.sample_s;
    const auto n = static_cast<std::size_t>(std::ceil(duration_s / c.sample_s)) + 2;
    w.v_ = kaimal_series(n, c.sample_s, c.mean_mps, w.sigma_, kaimal_length_scale(c.hub_height_m),
                         c.seed);
  } else if (c.kind == K::kOpenFast || c.kind == K::kCsv) {
    const TimeSeries s = c.kind == K::kOpenFast ? parse_openfast_wind(read_text(c.file), c.file)
                                                : parse_wind_csv(read_text(c.file), c.file);
    if (s.t.front() > 0.0) {
      throw std::runtime_error(c.file + ": starts at t = " + std::to_string(s.t.front()) +
                               " s, after the run's start at 0 s");
    }
    if (s.t.back() < duration_s) {
      throw std::runtime_error(c.file + ": ends at t = " + std::to_string(s.t.back()) +
                               " s, before the run does (" + std::to_string(duration_s) + " s)");
    }
    w.t_ = s.t;
    w.v_ = s.v;
  }
  return w;
}

double Wind::speed(double t) const noexcept {
  using K = WindConfig::Kind;
  switch (c_.kind) {
    case K::kConstant:
      return c_.mean_mps;
    case K::kStep:
      return t < c_.step_time_s ? c_.mean_mps : c_.step_to_mps;
    case K::kRamp:
      if (t <= c_.ramp_start_s) return c_.mean_mps;
      if (t >= c_.ramp_end_s) return c_.ramp_to_mps;
      return c_.mean_mps + (c_.ramp_to_mps - c_.mean_mps) * (t - c_.ramp_start_s) /
                               (c_.ramp_end_s - c_.ramp_start_s);
    case K::kSine:
      return std::max(
          0.0, c_.mean_mps + c_.sine_amplitude_mps *
                                 std::sin(2.0 * std::numbers::pi * c_.sine_frequency_hz * t));
    case K::kKaimal: {
      const double x = std::max(0.0, t) / dt_;
      const auto i = std::min(static_cast<std::size_t>(x), v_.size() - 2);
      const double f = std::min(1.0, x - static_cast<double>(i));
      return v_[i] + f * (v_[i + 1] - v_[i]);
    }
    case K::kOpenFast:
    case K::kCsv: {
      if (t <= t_.front()) return v_.front();
      if (t >= t_.back()) return v_.back();
      const auto it = std::upper_bound(t_.begin(), t_.end(), t);
      const auto i = static_cast<std::size_t>(it - t_.begin()) - 1;
      return v_[i] + (v_[i + 1] - v_[i]) * (t - t_[i]) / (t_[i + 1] - t_[i]);
    }
  }
  return c_.mean_mps;
}

}  // namespace wtsim::model
