// A sweep on Slurm, the parts that need no cluster: the Slurm commands' output parsed, the
// array's task numbering and ranges, sweep.json read back, and the array tasks run here one
// by one then merged: the same sweep.csv and trials as the local sweep. (The submission to a
// real one-node Slurm: tests/python/test_sweep_slurm.py.)
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "obsloc/app/slurm_client.hpp"
#include "obsloc/app/sweep.hpp"
#include "obsloc/app/sweep_definition.hpp"
#include "obsloc/app/sweep_slurm.hpp"
#include "obsloc/app/sweep_status.hpp"
#include "obsloc/io/atomic_file.hpp"

namespace obsloc {
namespace {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(SlurmClient, ParsesSqueueLines) {
  const auto s = parse_squeue("123|4|RUNNING|None\n123|5|PENDING|JobArrayTaskLimit\n124|N/A|PENDING|Dependency\n");
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].array_job, "123");
  EXPECT_EQ(s[0].task, 4);
  EXPECT_EQ(s[0].state, "RUNNING");
  EXPECT_EQ(s[1].reason, "JobArrayTaskLimit");
  EXPECT_EQ(s[2].task, -1);
  EXPECT_NE(message_of([] { parse_squeue("123|4|RUNNING\n"); }).find("'123|4|RUNNING'"), std::string::npos);
  EXPECT_NE(message_of([] { parse_squeue("123|x|RUNNING|None\n"); }).find("'x'"), std::string::npos);
}

TEST(SlurmClient, ParsesSacctExpandingPendingRangesAndSkippingSteps) {
  const auto s = parse_sacct(
      "77_0|COMPLETED\n77_0.batch|COMPLETED\n77_1|FAILED\n77_[2-4,6%2]|PENDING\n78|CANCELLED by 0\n");
  ASSERT_EQ(s.size(), 7u);
  EXPECT_EQ(s[1].task, 1);
  EXPECT_EQ(s[1].state, "FAILED");
  std::vector<int> pending;
  for (const auto& t : s) {
    if (t.state == "PENDING") pending.push_back(t.task);
  }
  EXPECT_EQ(pending, (std::vector<int>{2, 3, 4, 6}));
  EXPECT_EQ(s[6].array_job, "78");
  EXPECT_EQ(s[6].task, -1);
  EXPECT_EQ(s[6].state, "CANCELLED");
  EXPECT_NE(message_of([] { parse_sacct("abc_1|FAILED\n"); }).find("'abc_1'"), std::string::npos);
  EXPECT_NE(message_of([] { parse_sacct("77_[2-4|PENDING\n"); }).find("77_[2-4|PENDING"), std::string::npos);
}

TEST(SlurmSweep, ArrayRangesCompressSortedDistinctTasks) {
  EXPECT_EQ(array_ranges({5, 0, 1, 2, 3, 7, 8, 9, 3}), "0-3,5,7-9");
  EXPECT_EQ(array_ranges({4}), "4");
  EXPECT_EQ(array_ranges({}), "");
}

SweepDefinition tiny(const std::string& set, const std::string& seeds, int trials) {
  SweepDefinition d;
  d.sets.push_back(parse_sweep_set(set));
  d.base_config = "trial:\n  duration: 2.0\n";
  d.base_config_source = "base.yaml";
  d.seeds = parse_seed_list(seeds);
  d.trials = trials;
  d.controllers = {"nmpc", "random"};
  return d;
}

TEST(SlurmSweep, TasksAreCellThenSeedThenShard) {
  const SweepPlan plan = plan_sweep(tiny("random.period=1,2", "3,5", 3));
  const auto tasks = slurm_sweep_tasks(plan, 2);
  ASSERT_EQ(tasks.size(), 8u);
  EXPECT_EQ(tasks[0].cell, 0u);
  EXPECT_EQ(tasks[0].seed, 3u);
  EXPECT_EQ(tasks[0].shard, 1);
  EXPECT_EQ(tasks[1].shard, 2);
  EXPECT_EQ(tasks[2].seed, 5u);
  EXPECT_EQ(tasks[5].cell, 1u);
  EXPECT_EQ(tasks[5].seed, 3u);
  EXPECT_EQ(tasks[5].shard, 2);
  const CampaignSpec spec = slurm_task_spec(plan, "D", tasks[5], 2);
  EXPECT_EQ(spec.out_dir, "D/slurm/shards/random.period=2/seed-3/shard-2-of-2");
  EXPECT_EQ(shard_trials(spec).size(), 2u);  // trial 1 of 0..2, both controllers
  EXPECT_NE(message_of([&] { slurm_sweep_tasks(plan, 4); }).find("--shards 4"), std::string::npos);
  EXPECT_NE(message_of([&] { slurm_sweep_tasks(plan, 0); }).find("--shards 0"), std::string::npos);
}

TEST(SlurmSweep, SweepJsonReadsBackToTheSamePlanAndBadOnesAreNamed) {
  SweepDefinition d = tiny("task.formation=[1, 0],[2, 0]", "1-2", 4);
  d.robots = 3;
  d.sets.push_back(parse_sweep_set("nmpc.w_O=0.5,1"));
  d.baseline = "task.formation=%5B2%2C%200%5D,nmpc.w_O=1";
  const SweepPlan plan = plan_sweep(d);
  const ojson j = definition_json(plan);
  const SweepPlan back = plan_sweep(definition_from_json(j, "S/sweep.json"));
  EXPECT_EQ(definition_json(back), j);
  EXPECT_EQ(back.configs[3].yaml, plan.configs[3].yaml);

  for (const char* key : {"sets", "seeds", "trials", "controllers", "robots", "baseline", "base_config_yaml"}) {
    ojson bad = j;
    bad.erase(key);
    const std::string m = message_of([&] { definition_from_json(bad, "S/sweep.json"); });
    EXPECT_NE(m.find(std::string("S/sweep.json: key '") + key + "'"), std::string::npos) << m;
  }
  ojson bad = j;
  bad["seeds"] = {1, -2};
  const std::string negative = message_of([&] { definition_from_json(bad, "S/sweep.json"); });
  EXPECT_NE(negative.find("'seeds': -2"), std::string::npos) << negative;
  bad = j;
  bad["trials"] = "4";
  EXPECT_NE(message_of([&] { definition_from_json(bad, "S/sweep.json"); }).find("'trials'"), std::string::npos);
}

class SlurmSweepDir : public testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::path(testing::TempDir()) / ("obsloc_sweep_slurm_" + std::to_string(::getpid()));
    fs::remove_all(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
};

// What a result file says, less what measures the machine.
ojson without_timing(ojson j) {
  for (const char* k : {"wall_s", "solve_ms"}) j.erase(k);
  return j;
}

TEST_F(SlurmSweepDir, TasksRunOneByOneThenMergedEqualTheLocalSweep) {
  const SweepPlan plan = plan_sweep(tiny("sim.range_noise_std=0.1,0.3", "1-2", 3));
  const std::string local = (root_ / "local").string(), sharded = (root_ / "sharded").string();
  SweepRun run;
  run.out_dir = local;
  run.jobs = 2;
  obsloc::run_sweep(plan, run, nullptr);

  // As a submission leaves it (sweep.json, slurm.json), without sbatch.
  fs::create_directories(sharded);
  prepare_sweep_directory(sharded, plan, false);
  fs::create_directories(fs::path(sharded) / "slurm");
  write_file_atomically(sharded + "/slurm/slurm.json", R"({"shards": 2, "submissions": []})");
  SweepStatus st = sweep_status(sharded);
  ASSERT_EQ(st.tasks.size(), 8u);
  EXPECT_EQ(st.tasks[0].state, "not submitted");
  EXPECT_EQ(st.trials, 2 * 2 * 3 * 2);
  EXPECT_EQ(st.trials_finished, 0);

  for (int task = 7; task >= 0; --task) {  // any order
    const auto out = run_slurm_sweep_task(sharded, task, 1, nullptr);
    EXPECT_EQ(out.ran, task % 2 == 0 ? 4 : 2);  // shard 1 of trials 0..2: 0 and 2
    if (task == 4) {
      // Merging with tasks 0-3 missing: merges the other cell, names what is missing.
      const std::string m = message_of([&] { merge_slurm_sweep(sharded); });
      EXPECT_NE(m.find("2 campaigns still lack trials"), std::string::npos) << m;
      EXPECT_NE(m.find("sim.range_noise_std=0.1/seed-1 (tasks 0-1)"), std::string::npos) << m;
      EXPECT_TRUE(fs::exists(fs::path(sharded) / "cells" / "sim.range_noise_std=0.3" / "seed-2" / "summary.csv"));
    }
  }
  EXPECT_EQ(run_slurm_sweep_task(sharded, 3, 1, nullptr).ran, 0);  // resumed: nothing left
  EXPECT_NE(message_of([&] { run_slurm_sweep_task(sharded, 8, 1, nullptr); }).find("tasks 0..7"),
            std::string::npos);
  merge_slurm_sweep(sharded);
  st = sweep_status(sharded);
  EXPECT_EQ(st.trials_finished, st.trials);
  for (const auto& t : st.tasks) EXPECT_EQ(t.state, "finished");
  for (const auto& c : st.campaigns) EXPECT_TRUE(c.merged);

  // sweep.csv equal but for the timing columns; every trial's result equal but for timing.
  auto strip = [](const std::string& csv) {
    std::stringstream in(csv), out;
    std::string line;
    std::vector<bool> keep;
    while (std::getline(in, line)) {
      std::stringstream cells(line);
      std::string cell;
      std::size_t i = 0;
      const bool header = keep.empty();
      while (std::getline(cells, cell, ',')) {
        if (header) keep.push_back(cell.find("solve_ms") == std::string::npos && cell.find("wall_s") == std::string::npos);
        if (i < keep.size() && keep[i]) out << cell << ',';
        ++i;
      }
      out << '\n';
    }
    return out.str();
  };
  EXPECT_EQ(strip(read(fs::path(sharded) / "sweep.csv")), strip(read(fs::path(local) / "sweep.csv")));
  int compared = 0;
  for (const auto& f : fs::recursive_directory_iterator(fs::path(local) / "cells")) {
    if (f.path().extension() != ".json" || f.path().parent_path().parent_path().filename() != "results") continue;
    const fs::path other = fs::path(sharded) / fs::relative(f.path(), local);
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_EQ(without_timing(ojson::parse(read(other))), without_timing(ojson::parse(read(f.path())))) << other;
    // Merged by hard links: the shard keeps its file, no second copy.
    EXPECT_GE(fs::hard_link_count(other), 2u) << other;
    ++compared;
  }
  EXPECT_EQ(compared, 2 * 2 * 3 * 2);
}

}  // namespace
}  // namespace obsloc
