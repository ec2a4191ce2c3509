// Plausibility checks of a recording's ranges, velocities and yaw rates.
#include "obsloc/app/plausibility.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "obsloc/io/channels.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/sim/metrics.hpp"

namespace obsloc {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

// The flight-CSV names of robot r's fields (pair: i, j; swarm: _k) and of a pair's range.
std::string csv_field(bool swarm, int robot, const char* field) {
  if (swarm) return fmt::format("{}_{}", field, robot);
  static const char* const pair[2][3] = {{"vix", "viy", "ri"}, {"vjx", "vjy", "rj"}};
  const std::string f = field;
  const int k = f == "vx" ? 0 : f == "vy" ? 1 : 2;
  return pair[robot == 0 ? 0 : 1][k];
}
std::string csv_range(bool swarm, int a, int b) {
  return swarm ? fmt::format("range_{}_{}", a, b) : std::string("range");
}

// An LCM log's name of a flight-CSV field.
std::string lcm_field(int robot, const char* field) {
  const std::string f = field;
  return channel::odometry(robot) + "." + (f == "r" ? "yaw_rate" : f);
}
std::string lcm_range(bool swarm, int a, int b) {
  return swarm ? fmt::format("RANGE.range {}-{}", a, b) : std::string("RANGE.range");
}

struct Namer {
  bool swarm, lcm;
  const FieldNames& names;
  std::string robot(int r, const char* field) const {
    const std::string csv = csv_field(swarm, r, field);
    if (names) return names(csv);
    return lcm ? lcm_field(r, field) : csv;
  }
  std::string range(int a, int b) const {
    const std::string csv = csv_range(swarm, a, b);
    if (names) return names(csv);
    return lcm ? lcm_range(swarm, a, b) : csv;
  }
};

PlausibilityRobot robot_columns(const Namer& n, int r) {
  PlausibilityRobot robot;
  robot.vx_name = n.robot(r, "vx");
  robot.vy_name = n.robot(r, "vy");
  robot.yaw_rate_name = n.robot(r, "r");
  return robot;
}

std::string g(double v) { return fmt::format("{:.4g}", v); }

std::vector<double> present(const std::vector<std::optional<double>>& v) {
  std::vector<double> out;
  for (const auto& x : v)
    if (x) out.push_back(*x);
  return out;
}

// The last value at or before each sample.
std::vector<double> held(const std::vector<std::optional<double>>& v) {
  std::vector<double> out(v.size(), 0.0);
  double last = 0.0;
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (v[k]) last = *v[k];
    out[k] = last;
  }
  return out;
}

}  // namespace

PlausibilityInput plausibility_input(const FlightLog& log, const FieldNames& names) {
  const Namer n{false, log.stats.format == "lcm", names};
  PlausibilityInput in;
  in.noun = n.lcm && !names ? "field" : "column";
  in.robots = {robot_columns(n, 0), robot_columns(n, 1)};
  PlausibilityRanges ranges;
  ranges.name = n.range(0, 1);
  for (std::size_t k = 0; k < log.samples.size(); ++k) {
    const FlightSample& s = log.samples[k];
    in.utime.push_back(s.utime);
    for (int r = 0; r < 2; ++r) {
      PlausibilityRobot& robot = in.robots[static_cast<std::size_t>(r)];
      robot.vx.push_back(s.odometry[r].vx);
      robot.vy.push_back(s.odometry[r].vy);
      robot.yaw_rate.push_back(s.odometry[r].yaw_rate);
      robot.height.push_back(s.odometry[r].height);
      std::optional<double> yaw;
      if (s.truth && s.truth->has_poses) yaw = r == 0 ? s.truth->pose_i.yaw : s.truth->pose_j.yaw;
      robot.truth_yaw.push_back(yaw);
    }
    if (s.range) ranges.values.emplace_back(k, *s.range);
  }
  in.ranges.push_back(std::move(ranges));
  return in;
}

PlausibilityInput plausibility_input(const SwarmFlightLog& log, const FieldNames& names) {
  const Namer n{true, log.stats.format == "lcm", names};
  PlausibilityInput in;
  in.noun = n.lcm && !names ? "field" : "column";
  for (int r = 0; r < log.robots; ++r) in.robots.push_back(robot_columns(n, r));
  std::vector<PlausibilityRanges> pairs;
  auto pair_ranges = [&](int a, int b) -> PlausibilityRanges& {
    for (std::size_t k = 0; k < pairs.size(); ++k)
      if (pairs[k].a == a && pairs[k].b == b) return pairs[k];
    PlausibilityRanges p;
    p.name = n.range(a, b);
    p.a = a;
    p.b = b;
    pairs.push_back(std::move(p));
    return pairs.back();
  };
  for (std::size_t k = 0; k < log.samples.size(); ++k) {
    const SwarmFlightSample& s = log.samples[k];
    in.utime.push_back(s.utime);
    for (int r = 0; r < log.robots; ++r) {
      PlausibilityRobot& robot = in.robots[static_cast<std::size_t>(r)];
      const auto ru = static_cast<std::size_t>(r);
      const auto& o = ru < s.odometry.size() ? s.odometry[ru] : std::nullopt;
      robot.vx.push_back(o ? std::optional<double>(o->vx) : std::nullopt);
      robot.vy.push_back(o ? std::optional<double>(o->vy) : std::nullopt);
      robot.yaw_rate.push_back(o ? std::optional<double>(o->yaw_rate) : std::nullopt);
      robot.height.push_back(o ? std::optional<double>(o->height) : std::nullopt);
      std::optional<double> yaw;
      if (s.truth && ru < s.truth->poses.size()) yaw = s.truth->poses[ru].yaw;
      robot.truth_yaw.push_back(yaw);
    }
    for (const RangeRecord& r : s.ranges) {
      const int a = std::min(r.from_robot, r.to_robot), b = std::max(r.from_robot, r.to_robot);
      if (b < log.robots) pair_ranges(a, b).values.emplace_back(k, r.range);
    }
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const auto& p, const auto& q) { return std::pair(p.a, p.b) < std::pair(q.a, q.b); });
  in.ranges = std::move(pairs);
  return in;
}

std::vector<PlausibilityWarning> check_plausibility(const PlausibilityInput& in, double range_std) {
  std::vector<PlausibilityWarning> out;
  auto col = [&](const std::string& name) { return fmt::format("{} '{}'", in.noun, name); };
  auto warn = [&](const char* check, const std::string& name, const std::string& text) {
    out.push_back(PlausibilityWarning{check, name, col(name) + ": " + text});
  };
  const std::size_t n = in.utime.size();
  auto seconds = [&](std::size_t k) { return static_cast<double>(in.utime[k] - in.utime.front()) * 1e-6; };

  // Held speeds and heights per robot, for the range rates.
  std::vector<std::vector<double>> speed(in.robots.size()), height(in.robots.size());
  for (std::size_t r = 0; r < in.robots.size(); ++r) {
    const auto vx = held(in.robots[r].vx), vy = held(in.robots[r].vy);
    speed[r].resize(vx.size());
    for (std::size_t k = 0; k < vx.size(); ++k) speed[r][k] = std::hypot(vx[k], vy[k]);
    height[r] = held(in.robots[r].height);
  }

  for (const PlausibilityRanges& pr : in.ranges) {
    if (pr.values.empty()) continue;
    std::vector<double> v;
    for (const auto& x : pr.values) v.push_back(x.second);
    const double median = percentile(v, 0.5);
    if (median > kPlausibleMedianRange) {
      warn("range_median", pr.name,
           fmt::format("median {} (> {:g} m): {}", g(median), kPlausibleMedianRange,
                       median > 1000.0 ? "millimetres?" : "centimetres?"));
    }
    // Consecutive ranges against what the two robots' speeds allow over the interval.
    const auto a = static_cast<std::size_t>(pr.a), b = static_cast<std::size_t>(pr.b);
    if (a >= speed.size() || b >= speed.size()) continue;
    long pairs = 0, too_fast = 0;
    double worst_ratio = 0.0, worst_change = 0.0, worst_dt = 0.0, worst_bound = 0.0, worst_t = 0.0;
    const double noise = 4.0 * std::sqrt(2.0) * range_std;
    for (std::size_t m = 1; m < pr.values.size(); ++m) {
      const std::size_t p = pr.values[m - 1].first, q = pr.values[m].first;
      if (q <= p || q >= n) continue;
      double sa = 0.0, sb = 0.0;
      for (std::size_t k = p + 1; k <= q; ++k) {
        sa = std::max(sa, speed[a][k]);
        sb = std::max(sb, speed[b][k]);
      }
      const double dt = seconds(q) - seconds(p);
      const double dh = std::abs((height[b][q] - height[a][q]) - (height[b][p] - height[a][p]));
      const double bound = (sa + sb) * dt + dh + noise + 1e-3;
      const double change = std::abs(pr.values[m].second - pr.values[m - 1].second);
      ++pairs;
      if (change > bound) {
        ++too_fast;
        if (change / bound > worst_ratio) {
          worst_ratio = change / bound;
          worst_change = change;
          worst_dt = dt;
          worst_bound = bound;
          worst_t = seconds(q);
        }
      }
    }
    if (pairs >= 10 && static_cast<double>(too_fast) > kImplausibleRangeRateShare * static_cast<double>(pairs)) {
      warn("range_rate", pr.name,
           fmt::format("{} of {} changes between consecutive ranges ({:.0f} %) are faster than the "
                       "recorded velocities allow (|change| > (speed_a + speed_b) dt + |d dh| + "
                       "4 sqrt(2) ekf.range_std); the largest: {} in {} s at t = {} s where at most "
                       "{} is possible: {}",
                       too_fast, pairs, 100.0 * static_cast<double>(too_fast) / static_cast<double>(pairs),
                       g(worst_change), g(worst_dt), g(worst_t), g(worst_bound),
                       median > kPlausibleMedianRange ? "millimetres?" : "range or velocity units?"));
    }
  }

  for (const PlausibilityRobot& robot : in.robots) {
    for (const auto* c : {&robot.vx, &robot.vy}) {
      const std::vector<double> v = present(*c);
      long above = 0;
      double largest = 0.0;
      for (double x : v) {
        above += std::abs(x) > kPlausibleSpeed ? 1 : 0;
        largest = std::max(largest, std::abs(x));
      }
      if (above == 0) continue;
      const std::string& name = c == &robot.vx ? robot.vx_name : robot.vy_name;
      warn("speed", name,
           fmt::format("{} of {} values above {:g} m/s (largest |value| {}): {}", above, v.size(),
                       kPlausibleSpeed, g(largest), largest <= 1000.0 * kPlausibleSpeed ? "mm/s?" : "units?"));
    }
    // Yaw rate: against the ground truth's turning where there is enough of it, else by size.
    double sxx = 0.0, sxy = 0.0, syy = 0.0, turned = 0.0, span = 0.0;
    long steps = 0;
    for (std::size_t k = 1; k < n && k < robot.truth_yaw.size(); ++k) {
      if (!robot.truth_yaw[k] || !robot.truth_yaw[k - 1] || !robot.yaw_rate[k]) continue;
      const double dt = seconds(k) - seconds(k - 1);
      const double x = *robot.yaw_rate[k] * dt;
      const double y = wrap_angle(*robot.truth_yaw[k] - *robot.truth_yaw[k - 1]);
      sxx += x * x;
      sxy += x * y;
      syy += y * y;
      turned += std::abs(y);
      span += dt;
      ++steps;
    }
    const double corr = sxx > 0.0 && syy > 0.0 ? sxy / std::sqrt(sxx * syy) : 0.0;
    const double slope = sxx > 0.0 ? sxy / sxx : 0.0;
    if (steps >= 20 && turned >= 2.0 && corr > 0.5 && slope > 0.5 * kDegree && slope < 2.0 * kDegree) {
      warn("yaw_rate_vs_truth", robot.yaw_rate_name,
           fmt::format("the ground truth turned {} rad per unit of the integrated yaw rate over {} s "
                       "(correlation {:.2f}; pi/180 = 0.01745): degrees per second?",
                       g(slope), g(span), corr));
      continue;
    }
    std::vector<double> r = present(robot.yaw_rate);
    if (r.size() < 10) continue;
    for (double& x : r) x = std::abs(x);
    const double p99 = percentile(r, 0.99);
    if (p99 > kPlausibleYawRateP99) {
      warn("yaw_rate_magnitude", robot.yaw_rate_name,
           fmt::format("99th percentile of |value| {} (> {:.2f} rad/s, a turn per second): degrees per "
                       "second?", g(p99), kPlausibleYawRateP99));
    }
  }
  return out;
}

nlohmann::ordered_json to_json(const std::vector<PlausibilityWarning>& w) {
  nlohmann::ordered_json j;
  j["warnings"] = w.size();
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const auto& x : w) list.push_back({{"check", x.check}, {"column", x.column}, {"message", x.message}});
  j["list"] = list;
  return j;
}

}  // namespace obsloc
