// The swarm NMPC problem on Ceres: its blocks and residuals; Solve as the pair's.
#include "swarm_nmpc_ceres.hpp"

#include <stdexcept>
#include <string>

#include <ceres/ceres.h>

#include "nmpc_ceres.hpp"
#include "nmpc_costs.hpp"
#include "obsloc/model/swarm.hpp"
#include "swarm_nmpc_costs.hpp"

namespace obsloc {
namespace {

bool has_term(const NmpcProblem& problem, NmpcTermKind kind) {
  for (const NmpcTerm& term : problem.terms()) {
    if (term.kind == kind) return true;
  }
  return false;
}

// A J_O residual of stage k beyond those in the pair stages, and which blocks it reads:
// stage k's positions p_fk of `positions` (followers), then the velocities v_rk of
// `velocities` (robots).
struct SwarmObservabilityTerm {
  std::unique_ptr<ceres::CostFunction> cost;
  std::vector<int> positions, velocities;
};

// Stage k's J_O terms beyond the 0-f pairs' (none with nmpc.swarm_observability_pairs: star
// and the form sum, today's J_O).
std::vector<SwarmObservabilityTerm> swarm_observability_terms(
    const std::vector<std::unique_ptr<NmpcProblem>>& followers, const NmpcParams& p) {
  std::vector<SwarmObservabilityTerm> terms;
  if (!(p.w_O > 0.0)) return terms;
  const int robots = static_cast<int>(followers.size()) + 1;
  const std::vector<RobotPair> pairs = ranging_pairs(robots, p.swarm_observability_pairs);
  auto data = [&](int f) -> const NmpcStepData& { return followers[static_cast<std::size_t>(f - 1)]->data(); };
  if (p.swarm_observability_form == "soft_min") {
    std::vector<const NmpcStepData*> all;
    SwarmObservabilityTerm t;
    for (int f = 1; f < robots; ++f) {
      all.push_back(&data(f));
      t.positions.push_back(f);
    }
    for (int r = 0; r < robots; ++r) t.velocities.push_back(r);
    t.cost = std::make_unique<SwarmObservabilitySoftMin>(all, pairs, p.a_O, p.eps_O, p.w_O,
                                                         p.observability_distance_power,
                                                         p.swarm_observability_p);
    terms.push_back(std::move(t));
    return terms;
  }
  for (const RobotPair& q : pairs) {
    if (q.a == 0) continue;  // the 0-f pairs' J_O is in their pair stages
    SwarmObservabilityTerm t;
    t.cost = std::make_unique<FollowerPairObservabilityCost>(data(q.a), data(q.b), p.a_O, p.eps_O,
                                                             p.w_O, p.observability_distance_power);
    t.positions = {q.a, q.b};
    t.velocities = {q.a, q.b};
    terms.push_back(std::move(t));
  }
  return terms;
}

bool soft_min(const NmpcParams& p) { return p.swarm_observability_form == "soft_min"; }

ceres::Problem::Options problem_options() {
  ceres::Problem::Options options;
  options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  options.enable_fast_removal = false;
  return options;
}

}  // namespace

SwarmNmpcCeresSolver::SwarmNmpcCeresSolver(std::vector<std::unique_ptr<NmpcProblem>>& followers,
                                           std::vector<Eigen::VectorXd>& u,
                                           const std::vector<double>& follower_radius)
    : followers_(followers), u_(u), ceres_(std::make_unique<ceres::Problem>(problem_options())) {
  if (followers.empty()) throw std::invalid_argument("swarm NMPC: no followers");
  const NmpcProblem& first = *followers.front();
  const NmpcParams& p = first.params();
  const int n = first.horizon();
  const int robots = static_cast<int>(followers.size()) + 1;
  if (robots < 3 || u.size() != static_cast<std::size_t>(n) || u.front().size() != 2 * robots) {
    throw std::invalid_argument("swarm NMPC: 3 or more robots, 2M inputs a stage");
  }

  for (auto& follower : followers) {
    NmpcPlan& plan = follower->plan();
    for (int k = 0; k <= n; ++k) ceres_->AddParameterBlock(plan.x[k].data(), 2);
    ceres_->SetParameterBlockConstant(plan.x[0].data());  // 8c
  }
  // Robot r's velocity at stage k, a block of its own (follower f's stage reads v_0 and
  // v_f only, so the Jacobian has no structural zeros for the other robots).
  auto v = [&u](int k, int r) { return u[static_cast<std::size_t>(k)].data() + 2 * r; };
  for (int k = 0; k < n; ++k) {
    for (int r = 0; r < robots; ++r) {
      ceres_->AddParameterBlock(v(k, r), 2);
      for (int i = 0; i < 2; ++i) {  // 8e
        ceres_->SetParameterLowerBound(v(k, r), i, p.v_min);
        ceres_->SetParameterUpperBound(v(k, r), i, p.v_max);
      }
    }
  }
  const bool safe_radii = has_term(first, NmpcTermKind::kSafeDistance);
  const bool smoothing = has_term(first, NmpcTermKind::kSmoothing);
  for (int k = 0; k < n; ++k) {
    for (std::size_t f = 0; f < followers.size(); ++f) {
      NmpcPlan& plan = followers[f]->plan();
      ceres_->AddResidualBlock(new FollowerStageCost(make_stage_cost(*followers[f], k, !soft_min(p))),
                               nullptr, plan.x[k].data(), v(k, 0), v(k, static_cast<int>(f) + 1),
                               plan.x[k + 1].data());
    }
    for (SwarmObservabilityTerm& term : swarm_observability_terms(followers, p)) {
      std::vector<double*> blocks;
      for (int f : term.positions) blocks.push_back(followers[static_cast<std::size_t>(f - 1)]->plan().x[k].data());
      for (int r : term.velocities) blocks.push_back(v(k, r));
      ceres_->AddResidualBlock(term.cost.release(), nullptr, blocks);
    }
    if (safe_radii) {
      std::vector<double*> next;
      for (auto& follower : followers) next.push_back(follower->plan().x[k + 1].data());
      ceres_->AddResidualBlock(new FollowerSafeDistances(robots - 1, follower_radius, p.d_safe_weight),
                               nullptr, next);
    }
    for (int r = 0; smoothing && k > 0 && r < robots; ++r) {  // J_U, robot by robot
      ceres_->AddResidualBlock(new InputSmoothingCost<2>(p.w_U), nullptr, v(k - 1, r), v(k, r));
    }
  }
  ordering_ = std::make_shared<ceres::ParameterBlockOrdering>();
  for (auto& follower : followers) {
    for (int k = 1; k <= n; ++k) ordering_->AddElementToGroup(follower->plan().x[k].data(), 0);
  }
  for (int k = 0; k < n; ++k) {
    for (int r = 0; r < robots; ++r) ordering_->AddElementToGroup(v(k, r), 0);
  }
}

SwarmNmpcCeresSolver::~SwarmNmpcCeresSolver() = default;

double swarm_plan_observability_cost(const std::vector<std::unique_ptr<NmpcProblem>>& followers,
                                     const std::vector<Eigen::VectorXd>& u, const NmpcParams& params) {
  double j = 0.0;
  if (!soft_min(params)) {
    for (const auto& problem : followers) j += plan_observability_cost(*problem, params);
  }
  const std::vector<SwarmObservabilityTerm> terms = swarm_observability_terms(followers, params);
  std::vector<double> residuals;
  for (int k = 0; k < params.horizon; ++k) {
    for (const SwarmObservabilityTerm& term : terms) {
      std::vector<const double*> blocks;
      for (int f : term.positions) blocks.push_back(followers[static_cast<std::size_t>(f - 1)]->plan().x[k].data());
      for (int r : term.velocities) blocks.push_back(u[static_cast<std::size_t>(k)].data() + 2 * r);
      residuals.assign(static_cast<std::size_t>(term.cost->num_residuals()), 0.0);  // soft_min: one a pair
      term.cost->Evaluate(blocks.data(), residuals.data(), nullptr);
      for (double r : residuals) j += r * r;
    }
  }
  return j;
}

NmpcSolveReport SwarmNmpcCeresSolver::solve(const NmpcParams& settings) {
  for (const auto& follower : followers_) {
    if (!follower->plan().x[0].allFinite()) {
      NmpcSolveReport report;
      report.termination = "non-finite initial state";
      return report;
    }
  }
  NmpcSolveReport report = solve_nmpc_problem(*ceres_, ordering_, settings);
  bool finite = true;
  for (const auto& uk : u_) finite = finite && uk.allFinite();
  for (const auto& follower : followers_) {
    for (const auto& xk : follower->plan().x) finite = finite && xk.allFinite();
  }
  if (report.ok && !finite) {
    report.ok = false;
    report.termination = "non-finite plan";
  }
  return report;
}

double SwarmNmpcCeresSolver::cost() const {
  double cost = 0.0;
  ceres_->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  return 2.0 * cost;
}

}  // namespace obsloc
