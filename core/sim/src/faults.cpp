// Fault injection: burst state machines on the fault stream, then delay queues.
#include "obsloc/sim/faults.hpp"

#include <algorithm>
#include <cmath>

#include "obsloc/model/steps.hpp"

namespace obsloc {
namespace {

// Sub-streams of the fault stream, one per fault, so that turning one fault on does not
// shift another's draws.
enum class FaultStream : std::uint64_t { kDropout = 1, kNlos = 2, kScaleWalk = 3 };

Rng fault_rng(std::uint64_t trial_seed, FaultStream sub) {
  const std::uint64_t faults = mix_seed(trial_seed, static_cast<std::uint64_t>(RngStream::kFaults));
  return Rng(mix_seed(faults, static_cast<std::uint64_t>(sub)));
}

// One step of a burst process: a burst starts at a step outside a burst when `start_draw`
// is below `start_probability` and covers that step and the next steps - 1. Returns
// whether this step is in a burst.
bool burst_step(int& left, double start_draw, double start_probability, int steps) {
  if (left == 0 && steps > 0 && start_draw < start_probability) left = steps;
  if (left == 0) return false;
  --left;
  return true;
}

}  // namespace

bool FaultParams::any() const {
  return dropout_probability > 0.0 || (dropout_burst_rate > 0.0 && dropout_burst_duration > 0.0) ||
         (nlos_burst_rate > 0.0 && nlos_burst_duration > 0.0) || range_delay > 0.0 ||
         odometry_delay > 0.0 || !velocity_bias_i.isZero(0.0) || !velocity_bias_j.isZero(0.0) ||
         speed_scale_i != 1.0 || speed_scale_j != 1.0 || yaw_rate_scale_i != 1.0 ||
         yaw_rate_scale_j != 1.0 || scale_walk_std > 0.0 || range_scale != 1.0 ||
         range_offset != 0.0 || range_outage[1] > range_outage[0];
}

FaultInjector::FaultInjector(const FaultParams& params, double dt, std::uint64_t trial_seed)
    : params_(params),
      dropout_burst_start_probability_(params.dropout_burst_rate * dt),
      dropout_burst_steps_(whole_steps(params.dropout_burst_duration, dt)),
      nlos_burst_start_probability_(params.nlos_burst_rate * dt),
      nlos_burst_steps_(whole_steps(params.nlos_burst_duration, dt)),
      range_delay_steps_(whole_steps(params.range_delay, dt)),
      odometry_delay_steps_(whole_steps(params.odometry_delay, dt)),
      dt_(dt),
      dropout_rng_(fault_rng(trial_seed, FaultStream::kDropout)),
      nlos_rng_(fault_rng(trial_seed, FaultStream::kNlos)),
      scale_rng_(fault_rng(trial_seed, FaultStream::kScaleWalk)),
      scales_(params.speed_scale_i, params.yaw_rate_scale_i, params.speed_scale_j,
              params.yaw_rate_scale_j),
      range_queue_(static_cast<std::size_t>(range_delay_steps_)),
      odometry_queue_(static_cast<std::size_t>(odometry_delay_steps_)) {}

Measurements FaultInjector::apply(const Measurements& measured) {
  const FaultParams& p = params_;
  Measurements m = measured;

  // Odometry: scale (after its drift over this step), bias, then delay.
  if (p.scale_walk_std > 0.0) {
    const double step_std = p.scale_walk_std * std::sqrt(dt_);
    for (int k = 0; k < 4; ++k) {
      scales_[k] = std::clamp(scales_[k] + scale_rng_.normal(step_std), 0.1, 10.0);
    }
  }
  m.velocities[kVix] *= scales_[0];
  m.velocities[kViy] *= scales_[0];
  m.velocities[kRi] *= scales_[1];
  m.velocities[kVjx] *= scales_[2];
  m.velocities[kVjy] *= scales_[2];
  m.velocities[kRj] *= scales_[3];
  m.velocities.segment<3>(kVix) += p.velocity_bias_i;
  m.velocities.segment<3>(kVjx) += p.velocity_bias_j;
  if (odometry_delay_steps_ > 0) {
    odometry_queue_.push_back(DelayedVelocities{m.velocities, m.velocities_step});
    m.velocities = odometry_queue_.front().velocities;
    m.velocities_step = odometry_queue_.front().step;
    odometry_queue_.pop_front();
  }

  // Range: the draws happen every step, in a fixed order, whether or not a range is taken.
  // Wherever a flag is off its draws are skipped: its own sub-stream serves nothing else.
  bool lost = false;
  if (p.dropout_probability > 0.0 || dropout_burst_start_probability_ > 0.0) {
    const double independent = dropout_rng_.uniform(0.0, 1.0);
    const double start = dropout_rng_.uniform(0.0, 1.0);
    const bool in_burst = burst_step(dropout_burst_left_, start,
                                     dropout_burst_start_probability_, dropout_burst_steps_);
    lost = in_burst || independent < p.dropout_probability;
  }
  const double t = static_cast<double>(m.range_step) * dt_;
  if (t >= p.range_outage[0] && t < p.range_outage[1]) lost = true;
  bool nlos = false;
  if (nlos_burst_start_probability_ > 0.0) {
    const bool starting = nlos_burst_left_ == 0;
    nlos = burst_step(nlos_burst_left_, nlos_rng_.uniform(0.0, 1.0),
                      nlos_burst_start_probability_, nlos_burst_steps_);
    if (nlos && starting) nlos_bias_ = nlos_rng_.uniform(p.nlos_bias[0], p.nlos_bias[1]);
  }
  if (m.has_range) {
    m.range = std::max(0.0, p.range_scale * m.range + p.range_offset);
    if (nlos) {
      m.range += nlos_bias_;
      if (!lost) ++nlos_;
    }
    if (lost) {
      m.has_range = false;
      m.range = 0.0;
      ++dropped_;
    }
  }
  if (range_delay_steps_ > 0) {
    range_queue_.push_back(DelayedRange{m.has_range, m.range, m.range_step});
    m.has_range = range_queue_.front().has_range;
    m.range = range_queue_.front().range;
    m.range_step = range_queue_.front().step;
    range_queue_.pop_front();
  }
  return m;
}

}  // namespace obsloc
