// sweep.csv: one row per cell and campaign seed, the cell's swept values and the headline
// metrics of each controller, computed from the campaign directory's trial results.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/app/sweep_definition.hpp"

namespace obsloc {

// The headline metrics of one controller's trials (the `sim --json` objects of a campaign):
// trials, converged (every axis; a swarm: every follower), the slowest-axis convergence time's
// mean, median and max (an axis that never converged counts as trial_duration, as
// obsloc-compare counts it), the last-window position RMSE pooled over the trials
// (sqrt of the mean of x^2 + y^2) and of the median trial (hypot(x, y)), the pooled yaw RMSE,
// solver failures, and the two timing figures: the median of the trials' median solve times
// and the trials' summed wall time. Keys in that order, as the sweep.csv columns name them.
nlohmann::ordered_json headline_metrics(const std::vector<const nlohmann::ordered_json*>& results,
                                        double trial_duration);

// The per-controller column names of sweep.csv ("trials", "converged", ...), and those of
// them that measure the machine rather than the result.
const std::vector<std::string>& headline_columns();
const std::vector<std::string>& headline_timing_columns();

// Writes DIR/sweep.csv whole or not at all (atomic_file.hpp): columns cell, one per swept key,
// seed, then <controller>_<headline column> for each controller; a campaign directory not
// (yet) made leaves its row's metric cells empty (its trials 0).
void write_sweep_table(const std::string& sweep_dir, const SweepPlan& plan);

}  // namespace obsloc
