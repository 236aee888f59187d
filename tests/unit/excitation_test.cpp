// The identification's excitation (control::Excitation): the PRBS against the properties of a
// maximal-length sequence (counted here), the multisine against its closed-form RMS and its
// spectrum (a DFT written here), the window, and the constructor's refusals.

#include "wtsim/control/excitation.hpp"
#include "common.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace wtsim::control {
namespace {

using ::testing::HasSubstr;

using test::kPeriod;

ExcitationConfig prbs(int order, int hold = 1, double amplitude = 2.0, std::uint32_t seed = 1) {
  ExcitationConfig c;
  c.kind = ExcitationConfig::Kind::kPrbs;
  c.amplitude_nm = amplitude;
  c.start_s = 0.0;
  c.duration_s = 1e9;  // the whole test
  c.prbs_order = order;
  c.prbs_hold_cycles = hold;
  c.seed = seed;
  return c;
}

// n values of the signal at the cycle times start + k T.
std::vector<double> samples(Excitation& x, std::size_t n, double start = 0.0) {
  std::vector<double> v(n);
  for (std::size_t k = 0; k < n; ++k) v[k] = x.next(start + static_cast<double>(k) * kPeriod);
  return v;
}

std::vector<std::uint64_t> prime_factors(std::uint64_t n) {
  std::vector<std::uint64_t> f;
  for (std::uint64_t p = 2; p * p <= n; ++p) {
    if (n % p == 0) f.push_back(p);
    while (n % p == 0) n /= p;
  }
  if (n > 1) f.push_back(n);
  return f;
}

// The least period of the bit sequence is 2^n - 1 exactly: the sequence repeats after P bits
// (checked over a second period), and after none of P's largest proper divisors P/p (p prime),
// hence after no proper divisor of P (a least period divides every period). Balanced as an
// m-sequence is: 2^(n-1) ones and 2^(n-1) - 1 zeros in a period.
TEST(Prbs, PeriodIsTwoToTheOrderMinusOneForEveryOrder) {
  for (int n = 2; n <= 24; ++n) {
    SCOPED_TRACE("order " + std::to_string(n));
    const std::uint64_t period = (std::uint64_t{1} << n) - 1;
    Excitation x(prbs(n, 1, 2.0, 7), kPeriod);
    std::vector<bool> bits(period);
    std::uint64_t plus = 0;
    bool only_pm = true;
    for (std::uint64_t k = 0; k < period; ++k) {
      const double v = x.next(static_cast<double>(k) * kPeriod);
      only_pm = only_pm && (v == 2.0 || v == -2.0);
      bits[k] = v > 0.0;
      plus += v > 0.0 ? 1 : 0;
    }
    EXPECT_TRUE(only_pm);
    EXPECT_EQ(plus, std::uint64_t{1} << (n - 1));
    std::uint64_t mismatches = 0;
    for (std::uint64_t k = 0; k < period; ++k) {
      const double v = x.next(static_cast<double>(period + k) * kPeriod);
      mismatches += (v > 0.0) != bits[k] ? 1 : 0;
    }
    EXPECT_EQ(mismatches, 0u) << "not periodic with 2^n - 1";
    for (const std::uint64_t p : prime_factors(period)) {
      const std::uint64_t q = period / p;  // 1 when the period is prime: not constant
      bool repeats = true;
      for (std::uint64_t k = 0; k + q < period && repeats; ++k) repeats = bits[k] == bits[k + q];
      EXPECT_FALSE(repeats) << "periodic with " << q;
    }
  }
}

TEST(Prbs, EveryNonZeroStateOnceAPeriod) {
  // The windows of n consecutive bits of an m-sequence run through every non-zero n-bit word
  // once a period (the zero word never): counted for a few orders.
  for (int n : {3, 5, 8, 11}) {
    const std::uint64_t period = (std::uint64_t{1} << n) - 1;
    Excitation x(prbs(n, 1, 1.0, 3), kPeriod);
    const std::vector<double> v = samples(x, period + static_cast<std::size_t>(n));
    std::set<std::uint32_t> words;
    for (std::uint64_t k = 0; k < period; ++k) {
      std::uint32_t w = 0;
      for (int i = 0; i < n; ++i) w = (w << 1) | (v[k + static_cast<std::uint64_t>(i)] > 0.0);
      words.insert(w);
    }
    EXPECT_EQ(words.size(), period) << "order " << n;
    EXPECT_EQ(words.count(0u), 0u) << "order " << n;
  }
}

TEST(Prbs, EachBitHeldHoldCycles) {
  for (int hold : {1, 2, 3, 7}) {
    Excitation held(prbs(9, hold, 1.5, 11), kPeriod);
    Excitation plain(prbs(9, 1, 1.5, 11), kPeriod);
    const std::vector<double> v = samples(held, 3000);
    const std::vector<double> bits = samples(plain, 3000 / static_cast<std::size_t>(hold) + 1);
    for (std::size_t k = 0; k < v.size(); ++k) {
      ASSERT_EQ(v[k], bits[k / static_cast<std::size_t>(hold)]) << "hold " << hold << " k " << k;
    }
  }
}

TEST(Prbs, SeedsGiveShiftsOfOneSequence) {
  // Another seed starts the register elsewhere on the same cycle: a shifted copy.
  Excitation a(prbs(7, 1, 1.0, 1), kPeriod), b(prbs(7, 1, 1.0, 5), kPeriod);
  const std::vector<double> va = samples(a, 254), vb = samples(b, 127);
  bool found = false;
  for (std::size_t s = 0; s < 127 && !found; ++s) {
    bool same = true;
    for (std::size_t k = 0; k < 127 && same; ++k) same = va[s + k] == vb[k];
    found = same;
  }
  EXPECT_TRUE(found);
  // A seed whose derived state would be zero still runs (a non-zero state is taken).
  Excitation z(prbs(4, 1, 1.0, 0), kPeriod);
  const std::vector<double> vz = samples(z, 15);
  int plus = 0;
  for (double v : vz) plus += v > 0.0 ? 1 : 0;
  EXPECT_EQ(plus, 8);
}

TEST(Excitation, ZeroOutsideItsWindowAndStartsThereFresh) {
  ExcitationConfig c = prbs(6, 2, 3.0, 9);
  c.start_s = 1.0;
  c.duration_s = 2.0;
  Excitation x(c, kPeriod);
  Excitation ref(prbs(6, 2, 3.0, 9), kPeriod);
  EXPECT_FALSE(x.active(0.999));
  EXPECT_TRUE(x.active(1.0));
  EXPECT_TRUE(x.active(2.999));
  EXPECT_FALSE(x.active(3.0));
  // Cycles before the window: zero, and the sequence does not advance.
  for (int k = 0; k < 25; ++k) EXPECT_EQ(x.next(k * kPeriod), 0.0);
  std::vector<double> in;
  double t = 1.0;
  for (; t < 3.0 - 1e-9; t += kPeriod) in.push_back(x.next(t));
  EXPECT_EQ(in.size(), 50u);
  EXPECT_EQ(in, samples(ref, in.size()));
  for (int k = 0; k < 100; ++k) EXPECT_EQ(x.next(3.0 + k * kPeriod), 0.0);
  // reset(): the same sequence again.
  x.reset();
  std::vector<double> again;
  for (std::size_t k = 0; k < in.size(); ++k) again.push_back(x.next(1.0));
  EXPECT_EQ(again, in);
  // Disabled: none, or no duration.
  ExcitationConfig none = c;
  none.kind = ExcitationConfig::Kind::kNone;
  Excitation n(none, kPeriod);
  EXPECT_FALSE(none.enabled());
  EXPECT_EQ(n.next(2.0), 0.0);
  EXPECT_FALSE(n.active(2.0));
  ExcitationConfig empty = c;
  empty.duration_s = 0.0;
  EXPECT_FALSE(empty.enabled());
  Excitation e(empty, kPeriod);
  EXPECT_EQ(e.next(1.0), 0.0);
  EXPECT_EQ(c.end_s(), 3.0);
}

ExcitationConfig multisine(int components, double f_min, double f_max, double duration,
                           double amplitude = 2.0) {
  ExcitationConfig c;
  c.kind = ExcitationConfig::Kind::kMultisine;
  c.amplitude_nm = amplitude;
  c.start_s = 4.0;
  c.duration_s = duration;
  c.components = components;
  c.min_frequency_hz = f_min;
  c.max_frequency_hz = f_max;
  return c;
}

// The window's samples (M = duration/T of them, from the window's start).
std::vector<double> window(const ExcitationConfig& c) {
  Excitation x(c, kPeriod);
  const auto m = static_cast<std::size_t>(std::llround(c.duration_s / kPeriod));
  std::vector<double> v(m);
  for (std::size_t k = 0; k < m; ++k) v[k] = x.next(c.start_s + static_cast<double>(k) * kPeriod);
  EXPECT_EQ(x.next(c.end_s()), 0.0);
  return v;
}

// The DFT's amplitude spectrum on the 1/duration grid: |X_j| 2/M (a sine of amplitude a on bin j
// < M/2 gives a).
std::vector<double> amplitude_spectrum(const std::vector<double>& v) {
  const std::size_t m = v.size();
  std::vector<double> a(m / 2 + 1);
  for (std::size_t j = 0; j < a.size(); ++j) {
    std::complex<double> s = 0.0;
    for (std::size_t k = 0; k < m; ++k) {
      s += v[k] * std::polar(1.0, -2.0 * std::numbers::pi * static_cast<double>(j * k % m) /
                                      static_cast<double>(m));
    }
    a[j] = std::abs(s) * 2.0 / static_cast<double>(m);
  }
  return a;
}

// N sines of amplitude A sqrt(2/N) at distinct frequencies on the 1/duration grid, below the
// Nyquist frequency, sampled over the whole window: the mean square is exactly N (A^2 2/N)/2 =
// A^2 (the cross terms and the double-frequency terms sum to zero over whole periods).
TEST(Multisine, RmsOverItsWindowIsTheAmplitude) {
  for (auto [n, f_min, f_max, dur, amp] :
       {std::tuple{10, 0.1, 5.0, 20.0, 2.0}, std::tuple{1, 1.0, 1.0, 10.0, 0.5},
        std::tuple{32, 0.05, 12.0, 40.0, 3.0}, std::tuple{5, 0.5, 2.0, 8.0, 1.0}}) {
    SCOPED_TRACE("components " + std::to_string(n) + " duration " + std::to_string(dur));
    const std::vector<double> v = window(multisine(n, f_min, f_max, dur, amp));
    double ms = 0.0, mean = 0.0;
    for (double x : v) {
      ms += x * x;
      mean += x;
    }
    ms /= static_cast<double>(v.size());
    mean /= static_cast<double>(v.size());
    EXPECT_NEAR(std::sqrt(ms), amp, 1e-9 * amp);
    EXPECT_NEAR(mean, 0.0, 1e-9 * amp);
    // Each component's amplitude A sqrt(2/N) on its own bin, N bins in all, in [f_min, f_max].
    const std::vector<double> a = amplitude_spectrum(v);
    const double each = amp * std::sqrt(2.0 / n), df = 1.0 / dur;
    int lines = 0;
    for (std::size_t j = 0; j < a.size(); ++j) {
      if (a[j] < 1e-6 * amp) continue;
      ++lines;
      EXPECT_NEAR(a[j], each, 1e-9 * amp) << "bin " << j;
      const double f = static_cast<double>(j) * df;
      EXPECT_GE(f, f_min - 1e-9) << "bin " << j;
      EXPECT_LE(f, f_max + 1e-9) << "bin " << j;
    }
    EXPECT_EQ(lines, n);
  }
}

// Band edges off the 1/duration grid, and more components than the band holds grid frequencies:
// the lines stay distinct, on the grid, inside [f_min, f_max] (as many as fit), and the RMS is
// still the amplitude.
TEST(Multisine, LinesStayInTheBandOffTheGrid) {
  for (auto [n, f_min, f_max, dur] :
       {std::tuple{10, 0.12, 4.97, 10.0}, std::tuple{10, 0.1, 0.5, 10.0},
        std::tuple{8, 0.33, 0.61, 20.0}, std::tuple{6, 0.02, 3.0, 10.0},
        std::tuple{10, 0.5, 12.5, 10.0}, std::tuple{4, 12.3, 12.5, 10.0}}) {
    SCOPED_TRACE("components " + std::to_string(n) + " in [" + std::to_string(f_min) + ", " +
                 std::to_string(f_max) + "], duration " + std::to_string(dur));
    const double amp = 1.5, df = 1.0 / dur;
    const std::vector<double> v = window(multisine(n, f_min, f_max, dur, amp));
    const std::vector<double> a = amplitude_spectrum(v);
    // The grid frequencies j df in the band, below the Nyquist frequency (a line there would
    // sample as (-1)^k cos(phi): not a sine's RMS).
    int grid = 0;
    for (std::size_t j = 1; j < a.size(); ++j) {
      const double f = static_cast<double>(j) * df;
      grid += f >= f_min - 1e-9 && f <= f_max + 1e-9 && f < 0.5 / kPeriod - 1e-9 ? 1 : 0;
    }
    const int expected = std::min(n, grid);
    int lines = 0;
    for (std::size_t j = 0; j < a.size(); ++j) {
      if (a[j] < 1e-6 * amp) continue;
      ++lines;
      const double f = static_cast<double>(j) * df;
      EXPECT_GE(f, f_min - 1e-9) << "bin " << j;
      EXPECT_LE(f, f_max + 1e-9) << "bin " << j;
      EXPECT_NEAR(a[j], amp * std::sqrt(2.0 / expected), 1e-9 * amp) << "bin " << j;
    }
    EXPECT_EQ(lines, expected);
    double ms = 0.0;
    for (double x : v) ms += x * x;
    EXPECT_NEAR(std::sqrt(ms / static_cast<double>(v.size())), amp, 1e-9 * amp);
  }
}

TEST(Excitation, ConstructorRefusesBadFieldsNamingThem) {
  auto error = [](const ExcitationConfig& c, double period = kPeriod) -> std::string {
    try {
      Excitation x(c, period);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(no error)";
  };
  const ExcitationConfig p = prbs(11);
  EXPECT_THAT(error(p, 0.0), HasSubstr("period"));
  ExcitationConfig c = p;
  c.amplitude_nm = -1.0;
  EXPECT_THAT(error(c), HasSubstr("amplitude_nm"));
  c.amplitude_nm = std::nan("");
  EXPECT_THAT(error(c), HasSubstr("amplitude_nm"));
  c = p;
  c.start_s = -0.5;
  EXPECT_THAT(error(c), HasSubstr("start_s"));
  c = p;
  c.duration_s = -1.0;
  EXPECT_THAT(error(c), HasSubstr("duration_s"));
  c.duration_s = std::numeric_limits<double>::infinity();
  EXPECT_THAT(error(c), HasSubstr("duration_s"));
  for (int order : {1, 25, 0, -3}) {
    c = p;
    c.prbs_order = order;
    EXPECT_THAT(error(c), HasSubstr("prbs_order")) << order;
  }
  for (int hold : {0, 1001, -1}) {
    c = p;
    c.prbs_hold_cycles = hold;
    EXPECT_THAT(error(c), HasSubstr("prbs_hold_cycles")) << hold;
  }
  const ExcitationConfig m = multisine(10, 0.1, 5.0, 20.0);
  for (int n : {0, 33}) {
    c = m;
    c.components = n;
    EXPECT_THAT(error(c), HasSubstr("components")) << n;
  }
  c = m;
  c.min_frequency_hz = 0.0;
  EXPECT_THAT(error(c), HasSubstr("min_frequency_hz"));
  c = m;
  c.max_frequency_hz = 0.05;  // below min
  EXPECT_THAT(error(c), HasSubstr("max_frequency_hz"));
  c = m;
  c.max_frequency_hz = 12.6;  // above Nyquist (12.5 Hz at 40 ms)
  EXPECT_THAT(error(c), HasSubstr("Nyquist"));
  // A band holding no line of the 1/duration grid below the Nyquist frequency.
  c = multisine(3, 0.12, 0.18, 10.0);
  EXPECT_THAT(error(c), HasSubstr("max_frequency_hz: expected a band holding a multiple"));
  c = multisine(3, 12.5, 12.5, 10.0);
  EXPECT_THAT(error(c), HasSubstr("max_frequency_hz: expected a band holding a multiple"));
  c = multisine(1, 0.1, 0.1, 20.0);
  EXPECT_EQ(error(c), "(no error)");
  // The edges accepted: 0 amplitude, the Nyquist frequency itself, a PRBS of order 2 and 24.
  c = m;
  c.max_frequency_hz = 12.5;
  EXPECT_EQ(error(c), "(no error)");
  c = p;
  c.amplitude_nm = 0.0;
  EXPECT_EQ(error(c), "(no error)");
  c.prbs_order = 2;
  EXPECT_EQ(error(c), "(no error)");
  c.prbs_order = 24;
  c.prbs_hold_cycles = 1000;
  EXPECT_EQ(error(c), "(no error)");
  // A PRBS's multisine fields, and a multisine's PRBS fields, are not its business.
  c = p;
  c.components = 0;
  EXPECT_EQ(error(c), "(no error)");
}

TEST(Excitation, NamesRoundTrip) {
  for (auto k : {ExcitationConfig::Kind::kNone, ExcitationConfig::Kind::kPrbs,
                 ExcitationConfig::Kind::kMultisine}) {
    EXPECT_EQ(parse_excitation(to_string(k)), k);
  }
  EXPECT_FALSE(parse_excitation("PRBS").has_value());
}

}  // namespace
}  // namespace wtsim::control
