#include "wtsim/model/wind.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unsupported/Eigen/FFT>

#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <numeric>

namespace wtsim::model {
namespace {

using ::testing::HasSubstr;

TEST(Kaimal, IecParameters) {
  EXPECT_NEAR(iec_ntm_sigma('A', 8.0), 0.16 * (0.75 * 8.0 + 5.6), 1e-15);
  EXPECT_NEAR(iec_ntm_sigma('C', 10.0), 0.12 * 13.1, 1e-15);
  EXPECT_NEAR(kaimal_length_scale(30.0), 8.1 * 21.0, 1e-12);
  EXPECT_NEAR(kaimal_length_scale(90.0), 8.1 * 42.0, 1e-12);
  EXPECT_THROW(iec_ntm_sigma('D', 8.0), std::invalid_argument);
}

TEST(Kaimal, MeanSigmaAndSpectrumSlope) {
  const double dt = 0.05, v = 10.0, sigma = 1.5, l = kaimal_length_scale(30.0);
  const std::size_t n = 1 << 16;  // ~55 min
  const auto x = kaimal_series(n, dt, v, sigma, l, 12345);
  ASSERT_EQ(x.size(), n);
  const double mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(n);
  double var = 0.0;
  for (double s : x) var += (s - mean) * (s - mean);
  EXPECT_NEAR(mean, v, 1e-9);
  EXPECT_NEAR(std::sqrt(var / static_cast<double>(n)), sigma, 1e-9);
  // Periodogram, averaged in log-spaced bands from 0.5 to 5 Hz: slope of log S against log f
  // is -5/3 in the inertial subrange (f L/V >> 1).
  Eigen::FFT<double> fft;
  std::vector<double> centred(x.begin(), x.end());
  for (double& s : centred) s -= mean;
  std::vector<std::complex<double>> spec;
  fft.fwd(spec, centred);
  const double df = 1.0 / (static_cast<double>(n) * dt);
  std::vector<double> lf, ls;
  for (double f0 = 0.5; f0 < 5.0; f0 *= 1.25) {
    double sum = 0.0;
    int count = 0;
    for (auto m = static_cast<std::size_t>(f0 / df); m < static_cast<std::size_t>(1.25 * f0 / df);
         ++m) {
      sum += std::norm(spec[m]);
      ++count;
    }
    lf.push_back(std::log(f0 * std::sqrt(1.25)));
    ls.push_back(std::log(sum / count));
  }
  const double mx = std::accumulate(lf.begin(), lf.end(), 0.0) / lf.size();
  const double my = std::accumulate(ls.begin(), ls.end(), 0.0) / ls.size();
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < lf.size(); ++i) {
    sxy += (lf[i] - mx) * (ls[i] - my);
    sxx += (lf[i] - mx) * (lf[i] - mx);
  }
  EXPECT_NEAR(sxy / sxx, -5.0 / 3.0, 0.1);
}

TEST(Kaimal, SeedReproducesSeries) {
  WindConfig c;
  c.kind = WindConfig::Kind::kKaimal;
  c.mean_mps = 8.0;
  c.seed = 7;
  const Wind a = Wind::build(c, 100.0), b = Wind::build(c, 100.0);
  EXPECT_EQ(a.samples(), b.samples());
  c.seed = 8;
  EXPECT_NE(Wind::build(c, 100.0).samples(), a.samples());
  // Interpolated between samples.
  const double t = 3.3 * c.sample_s;
  EXPECT_NEAR(a.speed(t), a.samples()[3] + 0.3 * (a.samples()[4] - a.samples()[3]), 1e-12);
  EXPECT_NEAR(a.sigma(), 0.16 * (0.75 * 8.0 + 5.6), 1e-15);
}

TEST(Wind, AnalyticKinds) {
  WindConfig c;
  c.mean_mps = 8.0;
  c.kind = WindConfig::Kind::kStep;
  c.step_time_s = 5.0;
  c.step_to_mps = 12.0;
  Wind w = Wind::build(c, 10.0);
  EXPECT_EQ(w.speed(4.99), 8.0);
  EXPECT_EQ(w.speed(5.0), 12.0);
  c.kind = WindConfig::Kind::kRamp;
  c.ramp_start_s = 2.0;
  c.ramp_end_s = 4.0;
  c.ramp_to_mps = 10.0;
  w = Wind::build(c, 10.0);
  EXPECT_NEAR(w.speed(3.0), 9.0, 1e-15);
  EXPECT_EQ(w.speed(9.0), 10.0);
  c.kind = WindConfig::Kind::kSine;
  c.sine_amplitude_mps = 2.0;
  c.sine_frequency_hz = 0.25;
  w = Wind::build(c, 10.0);
  EXPECT_NEAR(w.speed(1.0), 10.0, 1e-12);
}

constexpr const char* kOpenFast = R"(! OpenFAST uniform wind file
! Time  Wind   Wind  Vert.  Horiz. Pwr.Law Lin.Vert. Gust  Upflow
# a hash comment
% a percent comment
   0.0   8.0    0.0   0.0    0.0    0.2     0.0      0.0
  10.0  10.0    5.0   0.0    0.0    0.2     0.0      1.0   0.0
  20.0  10.0    5.0   0.0    0.0    0.2     0.0      0.0   0.0
)";

TEST(OpenFastWind, CommentsColumnsGustAndInterpolation) {
  const TimeSeries s = parse_openfast_wind(kOpenFast, "w.hh");
  ASSERT_EQ(s.t.size(), 3u);
  EXPECT_EQ(s.v[0], 8.0);
  EXPECT_EQ(s.v[1], 11.0);  // speed + gust
  EXPECT_EQ(s.v[2], 10.0);
  const auto dir = std::filesystem::temp_directory_path() / "wtsim-wind-test.hh";
  std::ofstream(dir) << kOpenFast;
  WindConfig c;
  c.kind = WindConfig::Kind::kOpenFast;
  c.file = dir.string();
  const Wind w = Wind::build(c, 20.0);
  EXPECT_NEAR(w.speed(5.0), 9.5, 1e-12);
  EXPECT_NEAR(w.speed(15.0), 10.5, 1e-12);
  try {
    Wind::build(c, 30.0);
    FAIL() << "a file shorter than the run was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("ends at t = 20"));
  }
  std::filesystem::remove(dir);
}

TEST(OpenFastWind, BadLinesNamed) {
  try {
    parse_openfast_wind("! c\n0 8 0 0 0 0 0\n", "w.hh");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("w.hh:2:"));
    EXPECT_THAT(e.what(), HasSubstr("8 or 9 columns"));
  }
  EXPECT_THROW(parse_openfast_wind("0 8 0 0 0 0 0 0\n0 9 0 0 0 0 0 0\n", "w"), std::runtime_error);
}

TEST(CsvWind, HeaderCommentsAndErrors) {
  const TimeSeries s = parse_wind_csv("time_s,speed_mps\n# c\n0,7\n1,8\n", "w.csv");
  ASSERT_EQ(s.v.size(), 2u);
  EXPECT_EQ(s.v[1], 8.0);
  try {
    parse_wind_csv("time_s,speed_mps\n0,7\n1,x\n", "w.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("w.csv:3:"));
  }
  EXPECT_THROW(parse_wind_csv("0,7\n1,-2\n", "w.csv"), std::runtime_error);
}

}  // namespace
}  // namespace wtsim::model
