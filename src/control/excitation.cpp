#include "wtsim/control/excitation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace wtsim::control {

std::string_view to_string(ExcitationConfig::Kind k) {
  switch (k) {
    case ExcitationConfig::Kind::kNone:
      return "none";
    case ExcitationConfig::Kind::kPrbs:
      return "prbs";
    case ExcitationConfig::Kind::kMultisine:
      return "multisine";
  }
  return "?";
}

std::optional<ExcitationConfig::Kind> parse_excitation(std::string_view name) {
  for (auto k : {ExcitationConfig::Kind::kNone, ExcitationConfig::Kind::kPrbs,
                 ExcitationConfig::Kind::kMultisine}) {
    if (to_string(k) == name) return k;
  }
  return std::nullopt;
}

namespace {

// Galois feedback masks of maximal-length LFSRs, orders 2..24 (primitive polynomials; the
// period 2^n - 1 is checked in tests/unit/excitation_test.cpp).
constexpr std::array<std::uint32_t, 25> kTaps = {
    0,       0,       0x3,     0x6,      0xC,      0x14,     0x30,    0x60,   0xB8,
    0x110,   0x240,   0x500,   0xE08,    0x1C80,   0x3802,   0x6000,  0xD008, 0x12000,
    0x20400, 0x72000, 0x90000, 0x140000, 0x300000, 0x420000, 0xE10000};

[[noreturn]] void bad(const char* field, const std::string& expected) {
  throw std::invalid_argument(std::string("excitation ") + field + ": expected " + expected);
}

}  // namespace

Excitation::Excitation(const ExcitationConfig& c, double period_s)
    : c_(c), enabled_(c.enabled()), start_(c.start_s), end_(c.latest_end_s()) {
  if (!(period_s > 0.0)) bad("period", "a period > 0 s");
  if (!std::isfinite(c.amplitude_nm) || c.amplitude_nm < 0.0) bad("amplitude_nm", "a value >= 0");
  if (!std::isfinite(c.start_s) || c.start_s < 0.0) bad("start_s", "a time >= 0");
  if (!std::isfinite(c.duration_s) || c.duration_s < 0.0) bad("duration_s", "a duration >= 0");
  if (!std::isfinite(c.max_duration_s) || c.max_duration_s < 0.0) {
    bad("max_duration_s", "a duration >= 0");
  }
  if (c.kind == ExcitationConfig::Kind::kPrbs) {
    if (c.prbs_order < 2 || c.prbs_order > 24) bad("prbs_order", "an integer in [2, 24]");
    if (c.prbs_hold_cycles < 1 || c.prbs_hold_cycles > 1000) {
      bad("prbs_hold_cycles", "an integer in [1, 1000]");
    }
    taps_ = kTaps[static_cast<std::size_t>(c.prbs_order)];
  }
  if (c.kind == ExcitationConfig::Kind::kMultisine) {
    if (c.components < 1 || c.components > kMaxComponents) {
      bad("components", "an integer in [1, " + std::to_string(kMaxComponents) + "]");
    }
    const double nyquist = 0.5 / period_s;
    if (!(c.min_frequency_hz > 0.0) || !(c.max_frequency_hz >= c.min_frequency_hz) ||
        !(c.max_frequency_hz <= nyquist)) {
      bad("min_frequency_hz, max_frequency_hz",
          "0 < min <= max <= the Nyquist frequency " + std::to_string(nyquist) + " Hz");
    }
    // Log-spaced, each on the grid of 1/duration (whole periods in the window), distinct, in
    // [f_min, f_max] and below the Nyquist frequency: as many as the band holds. The grid line
    // by its index j (f = j df), so that two lines are never one frequency but for rounding.
    const double df = c.duration_s > 0.0 ? 1.0 / c.duration_s : 0.0;
    if (df > 0.0) {
      const double lo = std::max(1.0, std::ceil(c.min_frequency_hz / df - 1e-9));
      double hi = std::floor(c.max_frequency_hz / df + 1e-9);
      if (hi * df >= nyquist * (1.0 - 1e-12)) hi -= 1.0;  // the Nyquist line has no RMS of its own
      if (lo > hi) {
        bad("min_frequency_hz, max_frequency_hz",
            "a band holding a multiple of 1/duration_s (whole periods in the window) below the "
            "Nyquist frequency");
      }
      double last = 0.0;
      for (int i = 0; i < c.components; ++i) {
        const double x = c.components == 1 ? 0.0 : static_cast<double>(i) / (c.components - 1);
        const double f = c.min_frequency_hz * std::pow(c.max_frequency_hz / c.min_frequency_hz, x);
        double j = std::clamp(std::round(f / df), lo, hi);
        if (n_ > 0 && j <= last) j = last + 1.0;
        if (j > hi) break;
        omega_[static_cast<std::size_t>(n_)] = 2.0 * std::numbers::pi * j * df;
        last = j;
        ++n_;
      }
    }
    for (int i = 0; i < n_; ++i) {
      phase_[static_cast<std::size_t>(i)] =
          -std::numbers::pi * static_cast<double>(i) * static_cast<double>(i + 1) / n_;
    }
    component_amplitude_ = n_ > 0 ? c.amplitude_nm * std::sqrt(2.0 / n_) : 0.0;
  }
  reset();
}

void Excitation::reset() noexcept {
  // A non-zero start state from the seed, within the register's n bits.
  // (prbs_order is checked, 2..24, only for a PRBS: the others use the whole word.)
  const bool prbs = c_.kind == ExcitationConfig::Kind::kPrbs;
  const std::uint32_t mask = prbs ? (1u << c_.prbs_order) - 1u : ~0u;
  state_ = (c_.seed * 2654435761u) & mask;
  if (state_ == 0) state_ = 1;
  held_ = 0;
  level_ = 0.0;
  end_ = c_.latest_end_s();
}

double Excitation::next(double t) noexcept {
  if (!active(t)) return 0.0;
  switch (c_.kind) {
    case ExcitationConfig::Kind::kNone:
      return 0.0;
    case ExcitationConfig::Kind::kPrbs:
      if (held_ == 0) {
        const bool bit = (state_ & 1u) != 0;
        state_ >>= 1;
        if (bit) state_ ^= taps_;
        level_ = bit ? c_.amplitude_nm : -c_.amplitude_nm;
      }
      held_ = (held_ + 1) % c_.prbs_hold_cycles;
      return level_;
    case ExcitationConfig::Kind::kMultisine: {
      const double tau = t - start_;
      double sum = 0.0;
      for (int i = 0; i < n_; ++i) {
        const auto k = static_cast<std::size_t>(i);
        sum += std::cos(omega_[k] * tau + phase_[k]);
      }
      return component_amplitude_ * sum;
    }
  }
  return 0.0;
}

}  // namespace wtsim::control
