// The path of the running obsloc executable, for the processes it starts or has started
// (the live nodes, a Slurm sweep's batch scripts).
#pragma once

#include <unistd.h>

#include <stdexcept>
#include <string>

namespace obsloc::tools {

inline std::string self_exe() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) throw std::runtime_error("cannot find this executable (/proc/self/exe)");
  buf[n] = '\0';
  return buf;
}

}  // namespace obsloc::tools
