#pragma once
// The identification's excitation: a test signal added to the compensated command (the
// protection still limits the sum) over a window of the run. Real-time safe after construction.
//
//   prbs:      a maximal-length pseudo-random binary sequence (Galois LFSR of order n, period
//              2^n - 1 bits), +-amplitude, each bit held hold_cycles cycles: a flat spectrum up to
//              about 1/(2 hold T) (the first null at 1/(hold T)), so that every candidate delay's
//              taps are told apart
//   multisine: N sines, frequencies log-spaced in [f_min, f_max] (each rounded to a multiple of
//              1/duration inside the band and below the Nyquist frequency, distinct: fewer than
//              N when the band holds fewer), Schroeder phases phi_i = -pi i (i - 1)/N for a low
//              crest factor; each of amplitude amplitude sqrt(2/N), so that its RMS is the PRBS's
//
// Active for t in [start_s, end), zero outside: end is start_s + duration_s, or later when the
// window is extended (max_duration_s > duration_s): it then stays open until its owner closes it
// (close(), SelfTuning: once the cycles have given the identification its usable rows), at
// start_s + max_duration_s at the latest.

#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace wtsim::control {

struct ExcitationConfig {
  enum class Kind : std::uint8_t { kNone, kPrbs, kMultisine };
  Kind kind = Kind::kNone;
  double amplitude_nm = 0.0;
  double start_s = 0.0;
  double duration_s = 0.0;
  int prbs_order = 11;  // 2..24
  int prbs_hold_cycles = 1;
  int components = 10;  // multisine, 1..kMaxComponents
  double min_frequency_hz = 0.1;
  double max_frequency_hz = 5.0;  // <= the Nyquist frequency 1/(2T)
  std::uint32_t seed = 1;         // the LFSR's start state (a non-zero one is derived from it)
  // The longest the window may run when its cycles have not given the identification its
  // usable rows by start_s + duration_s (cycles late, feedback held): at most start_s + this.
  // Not above duration_s: the window is never extended.
  double max_duration_s = 0.0;

  double end_s() const { return start_s + duration_s; }  // the window's end, unless extended
  double latest_end_s() const { return start_s + std::max(duration_s, max_duration_s); }
  bool extendable() const { return max_duration_s > duration_s; }
  bool enabled() const { return kind != Kind::kNone && duration_s > 0.0; }
};

std::string_view to_string(ExcitationConfig::Kind k);  // "none", "prbs", "multisine"
std::optional<ExcitationConfig::Kind> parse_excitation(std::string_view name);

class Excitation {
 public:
  static constexpr int kMaxComponents = 32;

  // Throws std::invalid_argument naming the field.
  Excitation(const ExcitationConfig& c, double period_s);

  // Real-time safe. The value at cycle time t; call once per cycle, in time order (the PRBS
  // advances one bit every hold_cycles calls inside the window).
  double next(double t) noexcept;
  bool active(double t) const noexcept { return enabled_ && t >= start_ && t < end_; }
  // Real-time safe. The window ends at t (no later than its latest end): active() is false from
  // t on.
  void close(double t) noexcept { end_ = std::min(end_, t); }
  // The window's end: its latest until closed.
  double end_s() const noexcept { return end_; }
  // Real-time safe: back to the start of the sequence, the window open to its latest end.
  void reset() noexcept;

  const ExcitationConfig& config() const noexcept { return c_; }

 private:
  ExcitationConfig c_;
  bool enabled_;
  double start_, end_;
  std::uint32_t taps_ = 0, state_ = 1;
  int held_ = 0;
  double level_ = 0.0;
  int n_ = 0;
  std::array<double, kMaxComponents> omega_{}, phase_{};
  double component_amplitude_ = 0.0;
};

}  // namespace wtsim::control
