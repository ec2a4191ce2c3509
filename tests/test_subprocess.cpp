// run_program: exit codes, both streams kept apart, no deadlock on output larger than a pipe
// holds, a missing program named.
#include <gtest/gtest.h>

#include "obsloc/io/subprocess.hpp"

namespace obsloc {
namespace {

TEST(Subprocess, KeepsExitCodeAndBothStreams) {
  const ProgramResult r = run_program({"sh", "-c", "echo out; echo err >&2; exit 3"});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.out, "out\n");
  EXPECT_EQ(r.err, "err\n");
  EXPECT_EQ(run_program({"true"}).exit_code, 0);
  EXPECT_EQ(run_program({"sh", "-c", "kill -TERM $$"}).exit_code, 128 + 15);
}

TEST(Subprocess, DrainsBothPipesOfLargeOutput) {
  // 1 MB on each stream, written in turns: a reader of one pipe alone would block the child.
  const ProgramResult r =
      run_program({"sh", "-c", "i=0; while [ $i -lt 16 ]; do head -c 65536 /dev/zero; head -c 65536 /dev/zero >&2; i=$((i+1)); done"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out.size(), 16u * 65536u);
  EXPECT_EQ(r.err.size(), 16u * 65536u);
}

TEST(Subprocess, AMissingProgramIsNamed) {
  try {
    run_program({"obsloc-no-such-program", "--x"});
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'obsloc-no-such-program'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not on PATH"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace obsloc
