// obsloc sweep's orchestration: the --set and --seeds parsing, the product of cells and their
// names, every cell validated before anything runs, the refusal of another definition, resume.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "obsloc/app/sweep.hpp"
#include "obsloc/app/sweep_definition.hpp"
#include "obsloc/io/config.hpp"

namespace obsloc {
namespace {
namespace fs = std::filesystem;

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(Sweep, ParsesSetsWithListValuesAndRefusesBadOnes) {
  const SweepSet s = parse_sweep_set("nmpc.w_O=0.5, 1 ,2");
  EXPECT_EQ(s.key, "nmpc.w_O");
  EXPECT_EQ(s.values, (std::vector<std::string>{"0.5", "1", "2"}));
  const SweepSet f = parse_sweep_set("task.formation=[1, 0],[2, 0.5]");
  EXPECT_EQ(f.values, (std::vector<std::string>{"[1, 0]", "[2, 0.5]"}));
  for (const char* bad : {"nmpc.w_O", "=1", "nmpc..w_O=1", ".a=1", "a/b=1", "k=1,,2", "k=1,1",
                          "k=", "k=[1,2", "k=1]"}) {
    const std::string m = message_of([&] { parse_sweep_set(bad); });
    EXPECT_NE(m.find(std::string("'") + bad + "'"), std::string::npos) << bad << ": " << m;
  }
}

TEST(Sweep, ParsesSeedRangesAndLists) {
  EXPECT_EQ(parse_seed_list("1-3,7"), (std::vector<std::uint64_t>{1, 2, 3, 7}));
  EXPECT_EQ(parse_seed_list("5"), (std::vector<std::uint64_t>{5}));
  EXPECT_EQ(parse_seed_list("0-1"), (std::vector<std::uint64_t>{0, 1}));
  for (const char* bad : {"", "a", "3-1", "1,1", "1-3,2", "-1", "1-", "1,,2", "1-200000",
                          "99999999999999999999"}) {
    const std::string m = message_of([&] { parse_seed_list(bad); });
    EXPECT_NE(m.find("--seeds"), std::string::npos) << bad << ": " << m;
  }
}

TEST(Sweep, CellsAreTheProductFirstSetSlowestWithSafeNames) {
  const std::vector<SweepSet> sets{parse_sweep_set("nmpc.w_O=0.5,1,2"),
                                   parse_sweep_set("nmpc.horizon=25,50")};
  const auto cells = sweep_cells(sets);
  ASSERT_EQ(cells.size(), 6u);
  EXPECT_EQ(cells[0].name, "nmpc.w_O=0.5,nmpc.horizon=25");
  EXPECT_EQ(cells[1].name, "nmpc.w_O=0.5,nmpc.horizon=50");
  EXPECT_EQ(cells[5].name, "nmpc.w_O=2,nmpc.horizon=50");
  EXPECT_EQ(cells[3].values, (std::vector<std::string>{"1", "50"}));
  // A value's commas, brackets, blanks, slashes and '=' are escaped: one directory level, and
  // the name's own ',' and '=' stay separators.
  const auto odd = sweep_cells({parse_sweep_set("task.formation=[1, 0]"), parse_sweep_set("a=x/y=z")});
  ASSERT_EQ(odd.size(), 1u);
  EXPECT_EQ(odd[0].name, "task.formation=%5B1%2C%200%5D,a=x%2Fy%3Dz");
}

SweepDefinition tiny(const std::vector<std::string>& sets, const std::string& seeds = "1-2") {
  SweepDefinition d;
  for (const auto& s : sets) d.sets.push_back(parse_sweep_set(s));
  d.base_config = "trial:\n  duration: 1.0\n";
  d.base_config_source = "base.yaml";
  d.seeds = parse_seed_list(seeds);
  d.trials = 2;
  d.controllers = {"random"};
  return d;
}

TEST(Sweep, EveryCellIsValidatedAndTheErrorNamesTheSetAndValue) {
  const auto plan = plan_sweep(tiny({"random.period=1,2", "sim.range_noise_std=0.1,0.2"}));
  ASSERT_EQ(plan.configs.size(), 4u);
  EXPECT_EQ(plan.configs[3].config.random.period, 2.0);
  EXPECT_EQ(plan.configs[3].config.sim.range_noise_std, 0.2);
  EXPECT_EQ(plan.configs[3].config.trial.duration, 1.0);  // the base config under every cell
  EXPECT_EQ(plan.definition.baseline, "random.period=1,sim.range_noise_std=0.1");
  EXPECT_EQ(plan.trials(), 4 * 2 * 2);

  // The bad value is the last cell's: found before anything runs all the same.
  std::string m = message_of([] { plan_sweep(tiny({"random.period=1,2", "nmpc.horizon=50,abc"})); });
  EXPECT_NE(m.find("--set nmpc.horizon=50,abc"), std::string::npos) << m;
  EXPECT_NE(m.find("'abc'"), std::string::npos) << m;
  m = message_of([] { plan_sweep(tiny({"nmpc.horizon=50,-3"})); });
  EXPECT_NE(m.find("--set nmpc.horizon=50,-3"), std::string::npos) << m;
  EXPECT_NE(m.find("-3"), std::string::npos) << m;
  m = message_of([] { plan_sweep(tiny({"nmpc.horizn=50"})); });
  EXPECT_NE(m.find("unknown key 'nmpc.horizn'"), std::string::npos) << m;
  m = message_of([] { plan_sweep(tiny({"sim.range_noise_std=.nan"})); });
  EXPECT_NE(m.find("sim.range_noise_std"), std::string::npos) << m;
  EXPECT_THROW(plan_sweep(tiny({"nmpc.horizon=50,abc"})), ConfigError);
  // The definition's own errors.
  EXPECT_THROW(plan_sweep(tiny({})), std::invalid_argument);
  EXPECT_NE(message_of([] { plan_sweep(tiny({"nmpc.w_O=1", "nmpc.w_O=2"})); }).find("the same key"),
            std::string::npos);
  SweepDefinition d = tiny({"nmpc.w_O=1,2"});
  d.baseline = "nmpc.w_O=3";
  m = message_of([&] { plan_sweep(d); });
  EXPECT_NE(m.find("--baseline 'nmpc.w_O=3': no such cell (the cells: nmpc.w_O=1, nmpc.w_O=2)"),
            std::string::npos) << m;
  d.baseline = "nmpc.w_O=2";
  EXPECT_EQ(plan_sweep(d).definition.baseline, "nmpc.w_O=2");
}

class SweepDir : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::path(testing::TempDir()) / ("obsloc_sweep_" + std::to_string(::getpid()))).string();
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  SweepOutcome run(const SweepDefinition& d, bool force = false, int jobs = 2) {
    SweepRun r;
    r.out_dir = dir_;
    r.jobs = jobs;
    r.force = force;
    return run_sweep(plan_sweep(d), r, nullptr);
  }
  std::string dir_;
};

TEST_F(SweepDir, ResumesSkippingFinishedTrials) {
  const auto d = tiny({"random.period=1,2"});
  SweepOutcome o = run(d);
  EXPECT_EQ(o.ran, 2 * 2 * 2);
  EXPECT_EQ(o.campaigns, 4);
  const fs::path campaign = fs::path(dir_) / "cells" / "random.period=2" / "seed-2";
  EXPECT_TRUE(fs::exists(campaign / "campaign.json"));
  EXPECT_TRUE(fs::exists(campaign / "logs" / "random" / "trial-001.lcmlog"));
  EXPECT_TRUE(fs::exists(fs::path(dir_) / "sweep.csv"));
  o = run(d);
  EXPECT_EQ(o.ran, 0);
  EXPECT_EQ(o.skipped, 8);
  fs::remove(campaign / "results" / "random" / "trial-001.json");  // as if killed in it
  o = run(d);
  EXPECT_EQ(o.ran, 1);
  EXPECT_EQ(o.skipped, 7);
}

TEST_F(SweepDir, AnotherDefinitionIsRefusedNamingWhatDiffersUnlessForced) {
  run(tiny({"random.period=1,2"}, "1"));
  std::string m = message_of([&] { run(tiny({"random.period=1,3"}, "1")); });
  EXPECT_NE(m.find("another definition"), std::string::npos) << m;
  EXPECT_NE(m.find("'sets'"), std::string::npos) << m;
  EXPECT_NE(m.find("--force"), std::string::npos) << m;
  auto other_base = tiny({"random.period=1,2"}, "1");
  other_base.base_config = "trial:\n  duration: 1.5\n";
  m = message_of([&] { run(other_base); });
  EXPECT_NE(m.find("'base_config_yaml'"), std::string::npos) << m;
  m = message_of([&] { run(tiny({"random.period=1,2"}, "1-2")); });
  EXPECT_NE(m.find("'seeds' is [1] there, [1,2] here"), std::string::npos) << m;
  // Another baseline alone is no other sweep.
  auto baseline = tiny({"random.period=1,2"}, "1");
  baseline.baseline = "random.period=2";
  EXPECT_EQ(run(baseline).ran, 0);

  // Forced: the cell the new definition lacks goes, the shared campaigns are kept.
  const SweepOutcome o = run(tiny({"random.period=1,3"}, "1-2"), true);
  EXPECT_EQ(o.skipped, 2);  // random.period=1, seed 1
  EXPECT_EQ(o.ran, 6);
  EXPECT_FALSE(fs::exists(fs::path(dir_) / "cells" / "random.period=2"));
  EXPECT_TRUE(fs::exists(fs::path(dir_) / "cells" / "random.period=3" / "seed-2" / "campaign.json"));
}

TEST_F(SweepDir, ANonSweepDirectoryIsRefused) {
  fs::create_directories(dir_);
  std::ofstream(fs::path(dir_) / "notes.txt") << "mine\n";
  const std::string m = message_of([&] { run(tiny({"random.period=1"}, "1")); });
  EXPECT_NE(m.find("not a sweep directory"), std::string::npos) << m;
  EXPECT_NE(m.find("notes.txt"), std::string::npos) << m;
  EXPECT_FALSE(fs::exists(fs::path(dir_) / "cells"));
}

}  // namespace
}  // namespace obsloc
