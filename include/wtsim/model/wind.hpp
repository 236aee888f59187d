#pragma once
// Hub-height wind speed as a function of time. Built once (may allocate, may read files);
// speed() is real-time safe.

#include <cstdint>
#include <string>
#include <vector>

namespace wtsim::model {

struct WindConfig {
  enum class Kind { kConstant, kStep, kRamp, kSine, kKaimal, kOpenFast, kCsv };
  Kind kind = Kind::kConstant;
  double mean_mps = 8.0;
  // step: mean until step_time_s, then step_to_mps
  double step_time_s = 10.0;
  double step_to_mps = 10.0;
  // ramp: mean until ramp_start_s, linear to ramp_to_mps at ramp_end_s, then held
  double ramp_start_s = 10.0;
  double ramp_end_s = 20.0;
  double ramp_to_mps = 10.0;
  // sine: mean + amplitude sin(2 pi f t)
  double sine_amplitude_mps = 1.0;
  double sine_frequency_hz = 0.1;
  // kaimal: IEC 61400-1 normal turbulence, class A/B/C (I_ref 0.16/0.14/0.12) unless an
  // explicit intensity sigma/V is given (> 0)
  char turbulence_class = 'A';
  double turbulence_intensity = 0.0;
  double hub_height_m = 30.0;
  double sample_s = 0.05;
  std::uint64_t seed = 1;
  // openfast / csv
  std::string file;
};

// The wind of this kind is known ahead: speed(t) may be read at a time after the present one,
// as compensation.preview: wind does. True for every kind here: each is a closed form or a series
// built (or read) for the whole run before it starts (Wind::build); a live measured wind would
// not be. Past the end of a file's series speed() holds its last value.
constexpr bool known_ahead(WindConfig::Kind kind) noexcept {
  switch (kind) {  // every kind named: a new one must say
    case WindConfig::Kind::kConstant:
    case WindConfig::Kind::kStep:
    case WindConfig::Kind::kRamp:
    case WindConfig::Kind::kSine:
    case WindConfig::Kind::kKaimal:
    case WindConfig::Kind::kOpenFast:
    case WindConfig::Kind::kCsv:
      return true;
  }
  return false;
}

class Wind {
 public:
  // Throws std::runtime_error (naming file and line for files) on bad input, and when a file
  // does not cover [0, duration_s].
  static Wind build(const WindConfig& c, double duration_s);

  double speed(double time_s) const noexcept;
  // Standard deviation the Kaimal series was scaled to (0 for other kinds).
  double sigma() const { return sigma_; }
  const std::vector<double>& samples() const { return v_; }
  double sample_period() const { return dt_; }

 private:
  WindConfig c_;
  // A sampled series: uniform (dt_ > 0, from t = 0) or at times t_.
  std::vector<double> t_;
  std::vector<double> v_;
  double dt_ = 0.0;
  double sigma_ = 0.0;
};

// Kaimal spectrum as TurbSim uses it: S(f) = 4 sigma^2 (L/V) / (1 + 6 f L/V)^(5/3).
double kaimal_psd(double f_hz, double sigma, double length_scale_m, double mean_mps);
// IEC 61400-1: L = 8.1 Lambda, Lambda = 0.7 z_hub below 60 m, else 42 m.
double kaimal_length_scale(double hub_height_m);
// Normal turbulence model: sigma = I_ref (0.75 V + 5.6).
double iec_ntm_sigma(char turbulence_class, double mean_mps);
// A Kaimal series of at least n samples (rounded up to a power of two) at dt, mean V and standard
// deviation exactly sigma, from the seed (reproducible across runs and machines: phases from
// mt19937_64's raw output).
std::vector<double> kaimal_series(std::size_t n, double dt, double mean_mps, double sigma,
                                  double length_scale_m, std::uint64_t seed);

struct TimeSeries {
  std::vector<double> t;
  std::vector<double> v;
};
// OpenFAST uniform wind file: hub speed = column 2 + column 8 (gust).
TimeSeries parse_openfast_wind(const std::string& text, const std::string& name);
// Two columns, time_s and speed_mps; an optional header line; '#' comments.
TimeSeries parse_wind_csv(const std::string& text, const std::string& name);

}  // namespace wtsim::model
