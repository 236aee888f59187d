#include "wtsim/model/baseline_controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "wtsim/model/design.hpp"

namespace wtsim::model {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

void require(bool ok, const char* name, double v, const char* expected) {
  if (!ok) {
    throw ParameterError(std::string("baseline controller ") + name + " = " + std::to_string(v) +
                         ": expected " + expected);
  }
}

bool finite_positive(double v) {
  return std::isfinite(v) && v > 0.0;
}

}  // namespace

void BaselineParams::validate() const {
  const BaselineTorqueParams& t = torque;
  const BaselinePitchParams& p = pitch;
  require(finite_positive(filter_corner_hz), "filter_corner_hz", filter_corner_hz, "> 0");
  require(std::isfinite(t.cut_in_speed_radps) && t.cut_in_speed_radps >= 0.0, "cut_in_speed_radps",
          t.cut_in_speed_radps, ">= 0");
  require(std::isfinite(t.region2_speed_radps) && t.region2_speed_radps > t.cut_in_speed_radps,
          "region2_speed_radps", t.region2_speed_radps, "> cut_in_speed_radps");
  require(std::isfinite(t.region2_k_nms2) && t.region2_k_nms2 >= 0.0, "region2_k_nms2",
          t.region2_k_nms2, ">= 0");
  require(std::isfinite(t.rated_speed_radps) && t.rated_speed_radps > t.region2_speed_radps,
          "rated_speed_radps", t.rated_speed_radps, "> region2_speed_radps");
  require(finite_positive(t.rated_power_w), "rated_power_w", t.rated_power_w, "> 0");
  require(finite_positive(t.slip_percent), "slip_percent", t.slip_percent, "> 0");
  require(
      std::isfinite(t.max_torque_nm) && t.max_torque_nm >= t.rated_power_w / t.rated_speed_radps,
      "max_torque_nm", t.max_torque_nm, ">= rated_power_w / rated_speed_radps");
  require(finite_positive(t.torque_rate_limit_nmps), "torque_rate_limit_nmps",
          t.torque_rate_limit_nmps, "> 0");
  require(std::isfinite(t.region3_min_pitch_deg), "region3_min_pitch_deg", t.region3_min_pitch_deg,
          "a finite number");
  require(finite_positive(p.reference_speed_radps), "pitch reference_speed_radps",
          p.reference_speed_radps, "> 0");
  require(std::isfinite(p.kp_s) && p.kp_s >= 0.0, "pitch kp_s", p.kp_s, ">= 0");
  require(finite_positive(p.ki), "pitch ki", p.ki, "> 0");
  require(finite_positive(p.kk_deg), "pitch kk_deg", p.kk_deg, "> 0");
  require(std::isfinite(p.min_deg) && std::isfinite(p.max_deg) && p.min_deg < p.max_deg,
          "pitch min_deg", p.min_deg, "< max_deg");
  require(finite_positive(p.rate_limit_degps), "pitch rate_limit_degps", p.rate_limit_degps, "> 0");
  // Region 2 1/2 must meet K w^2 below rated: the discriminant of K w^2 = S25 (w - w_sync).
  const double sync = t.rated_speed_radps / (1.0 + 0.01 * t.slip_percent);
  const double s25 = (t.rated_power_w / t.rated_speed_radps) / (t.rated_speed_radps - sync);
  require(s25 * (s25 - 4.0 * t.region2_k_nms2 * sync) >= 0.0, "region2_k_nms2", t.region2_k_nms2,
          "low enough that K w^2 meets region 2 1/2's slip line below rated speed");
}

BaselineController::BaselineController(const BaselineParams& p) : p_(p) {
  p_.validate();
  const BaselineTorqueParams& t = p_.torque;
  sync_speed_ = t.rated_speed_radps / (1.0 + 0.01 * t.slip_percent);
  slope15_ = t.region2_k_nms2 * t.region2_speed_radps * t.region2_speed_radps /
             (t.region2_speed_radps - t.cut_in_speed_radps);
  slope25_ = (t.rated_power_w / t.rated_speed_radps) / (t.rated_speed_radps - sync_speed_);
  trans_speed_ =
      t.region2_k_nms2 == 0.0
          ? sync_speed_
          : (slope25_ - std::sqrt(slope25_ * (slope25_ - 4.0 * t.region2_k_nms2 * sync_speed_))) /
                (2.0 * t.region2_k_nms2);
}

double BaselineController::torque_law(double w, double last_pitch_rad) const noexcept {
  const BaselineTorqueParams& t = p_.torque;
  double tq = 0.0;
  if (w >= t.rated_speed_radps || last_pitch_rad >= t.region3_min_pitch_deg * kDeg) {
    tq = w > 0.0 ? t.rated_power_w / w : t.max_torque_nm;
  } else if (w <= t.cut_in_speed_radps) {
    tq = 0.0;
  } else if (w < t.region2_speed_radps) {
    tq = slope15_ * (w - t.cut_in_speed_radps);
  } else if (w < trans_speed_) {
    tq = t.region2_k_nms2 * w * w;
  } else {
    tq = slope25_ * (w - sync_speed_);
  }
  return std::min(tq, t.max_torque_nm);
}

bool BaselineController::start(const ControllerInputs& in, ControllerDemands& out) {
  const BaselinePitchParams& p = p_.pitch;
  speed_f_ = in.generator_speed_radps;
  last_time_ = in.time_s;
  last_pitch_ = in.pitch_rad;
  const double gk = 1.0 / (1.0 + last_pitch_ / (p.kk_deg * kDeg));
  integral_ = last_pitch_ / (gk * p.ki);
  last_torque_ = torque_law(speed_f_, last_pitch_);
  out.generator_torque_nm = last_torque_;
  out.pitch_rad = last_pitch_;
  return true;
}

bool BaselineController::step(const ControllerInputs& in, ControllerDemands& out) noexcept {
  const BaselinePitchParams& p = p_.pitch;
  const double dt = in.time_s - last_time_;
  if (!(dt > 0.0)) {  // no time has passed: the last demands
    out.generator_torque_nm = last_torque_;
    out.pitch_rad = last_pitch_;
    return true;
  }
  last_time_ = in.time_s;
  const double a = std::exp(-2.0 * std::numbers::pi * p_.filter_corner_hz * dt);
  speed_f_ = (1.0 - a) * in.generator_speed_radps + a * speed_f_;

  // Torque: the law at the filtered speed, then the rate limit from the last demand.
  const double rate = p_.torque.torque_rate_limit_nmps * dt;
  const double law = torque_law(speed_f_, last_pitch_);
  last_torque_ = std::clamp(law, last_torque_ - rate, last_torque_ + rate);

  // Pitch: the gain-scheduled PI on the filtered speed, from the last command's gain.
  const double min = p.min_deg * kDeg, max = p.max_deg * kDeg;
  const double gk = 1.0 / (1.0 + last_pitch_ / (p.kk_deg * kDeg));
  const double err = speed_f_ - p.reference_speed_radps;
  integral_ = std::clamp(integral_ + err * dt, min / (gk * p.ki), max / (gk * p.ki));
  const double total = std::clamp(gk * (p.kp_s * err + p.ki * integral_), min, max);
  const double step = p.rate_limit_degps * kDeg * dt;
  last_pitch_ = std::clamp(std::clamp(total, in.pitch_rad - step, in.pitch_rad + step), min, max);

  out.generator_torque_nm = last_torque_;
  out.pitch_rad = last_pitch_;
  return true;
}

}  // namespace wtsim::model
