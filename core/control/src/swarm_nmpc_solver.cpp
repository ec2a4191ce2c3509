// The swarm NMPC problem: its blocks and residuals, on a ceres::Problem (Solve as the pair's)
// or on StageLeastSquares.
#include "swarm_nmpc_solver.hpp"

#include <limits>
#include <stdexcept>
#include <string>

#include <ceres/ceres.h>

#include "nmpc_ceres.hpp"
#include "nmpc_costs.hpp"
#include "stage_least_squares.hpp"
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

}  // namespace

SwarmNmpcSolver::SwarmNmpcSolver(std::vector<std::unique_ptr<NmpcProblem>>& followers,
                                 std::vector<Eigen::VectorXd>& u, const std::vector<double>& follower_radius,
                                 const std::string& back_end)
    : followers_(followers), u_(u) {
  if (followers.empty()) throw std::invalid_argument("swarm NMPC: no followers");
  const NmpcProblem& first = *followers.front();
  const NmpcParams& p = first.params();
  const int n = first.horizon();
  const int robots = static_cast<int>(followers.size()) + 1;
  if (robots < 3 || u.size() != static_cast<std::size_t>(n) || u.front().size() != 2 * robots) {
    throw std::invalid_argument("swarm NMPC: 3 or more robots, 2M inputs a stage");
  }
  // Robot r's velocity at stage k, a block of its own (follower f's stage reads v_0 and
  // v_f only, so the Jacobian has no structural zeros for the other robots).
  auto v = [&u](int k, int r) { return u[static_cast<std::size_t>(k)].data() + 2 * r; };
  auto position = [&followers](std::size_t f, int k) {
    return followers[f]->plan().x[static_cast<std::size_t>(k)].data();
  };

  if (back_end == "ceres") {
    ceres_ = make_nmpc_ceres_problem();
    for (std::size_t f = 0; f < followers.size(); ++f) {
      for (int k = 0; k <= n; ++k) ceres_->AddParameterBlock(position(f, k), 2);
      ceres_->SetParameterBlockConstant(position(f, 0));  // 8c
    }
    for (int k = 0; k < n; ++k) {
      for (int r = 0; r < robots; ++r) {
        ceres_->AddParameterBlock(v(k, r), 2);
        for (int i = 0; i < 2; ++i) {  // 8e
          ceres_->SetParameterLowerBound(v(k, r), i, p.v_min);
          ceres_->SetParameterUpperBound(v(k, r), i, p.v_max);
        }
      }
    }
    ordering_ = std::make_shared<ceres::ParameterBlockOrdering>();
    for (std::size_t f = 0; f < followers.size(); ++f) {
      for (int k = 1; k <= n; ++k) ordering_->AddElementToGroup(position(f, k), 0);
    }
    for (int k = 0; k < n; ++k) {
      for (int r = 0; r < robots; ++r) ordering_->AddElementToGroup(v(k, r), 0);
    }
  } else if (back_end == "stagewise") {
    // Stage k: the inputs of stage k (8e), then the positions they lead to; p_f0 is not a
    // variable (8c).
    stagewise_ = std::make_unique<StageLeastSquares>(n);
    const double inf = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k) {
      for (int r = 0; r < robots; ++r) stagewise_->add_variable(k, v(k, r), 2, p.v_min, p.v_max);
      for (std::size_t f = 0; f < followers.size(); ++f) stagewise_->add_variable(k, position(f, k + 1), 2, -inf, inf);
    }
  } else {
    throw std::invalid_argument("swarm NMPC: no solver '" + back_end + "' (stagewise, ceres)");
  }
  auto add = [this](std::unique_ptr<ceres::CostFunction> cost, const std::vector<double*>& blocks) {
    if (ceres_) {
      ceres_->AddResidualBlock(cost.release(), nullptr, blocks);
    } else {
      stagewise_->add_residual(std::move(cost), blocks);
    }
  };

  const bool safe_radii = has_term(first, NmpcTermKind::kSafeDistance);
  const bool smoothing = has_term(first, NmpcTermKind::kSmoothing);
  for (int k = 0; k < n; ++k) {
    for (std::size_t f = 0; f < followers.size(); ++f) {
      add(std::make_unique<FollowerStageCost>(make_stage_cost(*followers[f], k, !soft_min(p))),
          {position(f, k), v(k, 0), v(k, static_cast<int>(f) + 1), position(f, k + 1)});
    }
    for (SwarmObservabilityTerm& term : swarm_observability_terms(followers, p)) {
      std::vector<double*> blocks;
      for (int f : term.positions) blocks.push_back(position(static_cast<std::size_t>(f - 1), k));
      for (int r : term.velocities) blocks.push_back(v(k, r));
      add(std::move(term.cost), blocks);
    }
    if (safe_radii) {
      std::vector<double*> next;
      for (std::size_t f = 0; f < followers.size(); ++f) next.push_back(position(f, k + 1));
      add(std::make_unique<FollowerSafeDistances>(robots - 1, follower_radius, p.d_safe_weight), next);
    }
    for (int r = 0; smoothing && k > 0 && r < robots; ++r) {  // J_U, robot by robot
      add(std::make_unique<InputSmoothingCost<2>>(p.w_U), {v(k - 1, r), v(k, r)});
    }
  }
}

SwarmNmpcSolver::~SwarmNmpcSolver() = default;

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

NmpcSolveReport SwarmNmpcSolver::solve(const NmpcParams& settings) {
  for (const auto& follower : followers_) {
    if (!follower->plan().x[0].allFinite()) {
      NmpcSolveReport report;
      report.termination = "non-finite initial state";
      return report;
    }
  }
  NmpcSolveReport report =
      ceres_ ? solve_nmpc_problem(*ceres_, ordering_, settings) : stagewise_->solve(settings);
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

double SwarmNmpcSolver::cost() const {
  if (stagewise_) return stagewise_->cost();
  double cost = 0.0;
  ceres_->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  return 2.0 * cost;
}

}  // namespace obsloc
