#pragma once
// A fixed-bin histogram for latencies: storage allocated once at construction, record() is
// real-time safe (no allocation, no locks; one writer). Percentiles are read off the bins
// (upper edge of the bin holding the rank), min/max/mean are exact.

#include <cstdint>
#include <limits>
#include <vector>

namespace wtsim::dsp {

class Histogram {
 public:
  // bins of width bin_width covering [0, bin_width * bins); larger values go to an overflow bin
  // (and still count in max).
  Histogram(double bin_width, std::size_t bins) : width_(bin_width), counts_(bins + 1, 0) {}

  void record(double v) noexcept {
    if (!(v >= 0.0)) v = 0.0;
    const double b = v / width_;
    const std::size_t i = b >= static_cast<double>(counts_.size() - 1)
                              ? counts_.size() - 1
                              : static_cast<std::size_t>(b);
    ++counts_[i];
    ++n_;
    sum_ += v;
    if (v > max_) max_ = v;
    if (v < min_) min_ = v;
  }
  std::uint64_t count() const noexcept { return n_; }
  double max() const noexcept { return n_ ? max_ : 0.0; }
  double min() const noexcept { return n_ ? min_ : 0.0; }
  double mean() const noexcept { return n_ ? sum_ / static_cast<double>(n_) : 0.0; }
  // The p-quantile (0 < p <= 1): upper edge of the bin holding rank ceil(p n), capped at max;
  // a rank in the overflow bin gives the exact max (the bin has no upper edge).
  double percentile(double p) const noexcept {
    if (n_ == 0) return 0.0;
    auto rank = static_cast<std::uint64_t>(p * static_cast<double>(n_) + 0.999999999);
    if (rank < 1) rank = 1;
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < counts_.size(); ++i) {
      seen += counts_[i];
      if (seen >= rank) {
        if (i + 1 == counts_.size()) return max_;
        const double edge = static_cast<double>(i + 1) * width_;
        return edge < max_ ? edge : max_;
      }
    }
    return max_;
  }
  double bin_width() const noexcept { return width_; }
  // The top of the bins, bin_width * bins: a percentile whose rank lies above it is the max.
  double range() const noexcept { return width_ * static_cast<double>(counts_.size() - 1); }
  const std::vector<std::uint64_t>& counts() const noexcept { return counts_; }

 private:
  double width_;
  std::vector<std::uint64_t> counts_;
  std::uint64_t n_ = 0;
  double sum_ = 0.0;
  double max_ = 0.0;
  double min_ = std::numeric_limits<double>::infinity();
};

}  // namespace wtsim::dsp
