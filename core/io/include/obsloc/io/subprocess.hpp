// Running another program (sbatch, squeue, sacct) to completion and capturing what it printed.
#pragma once

#include <string>
#include <vector>

namespace obsloc {

struct ProgramResult {
  int exit_code = 0;    // the program's exit status; 128 + N when killed by signal N
  std::string out;      // its standard output
  std::string err;      // its standard error
};

// Runs argv[0] (looked up on PATH when it holds no '/') with argv, no shell, and waits for it.
// Throws std::runtime_error naming the program when it cannot be started (not installed, not
// on PATH, not executable); a program that starts and fails returns its exit code.
ProgramResult run_program(const std::vector<std::string>& argv);

}  // namespace obsloc
