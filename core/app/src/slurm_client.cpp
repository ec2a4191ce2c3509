// The Slurm commands: argument lists, exit codes turned into messages, their output parsed.
#include "obsloc/app/slurm_client.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "obsloc/io/subprocess.hpp"

namespace obsloc {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string part;
  std::stringstream ss(s);
  while (std::getline(ss, part, sep)) out.push_back(part);
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}

int parse_task(const std::string& text, const std::string& line) {
  if (!all_digits(text) || text.size() > 9) {
    throw std::runtime_error(fmt::format("cannot read the array task '{}' in the line '{}'", text, line));
  }
  return std::stoi(text);
}

std::string joined(const std::vector<std::string>& jobs) {
  std::string s;
  for (const auto& j : jobs) s += (s.empty() ? "" : ",") + j;
  return s;
}

std::string command_failure(const std::string& what, const ProgramResult& r) {
  std::string msg = trim(r.err.empty() ? r.out : r.err);
  return fmt::format("{} failed (exit {}){}{}", what, r.exit_code, msg.empty() ? "" : ": ", msg);
}

}  // namespace

std::string sbatch(const std::vector<std::string>& args) {
  std::vector<std::string> argv{"sbatch", "--parsable"};
  argv.insert(argv.end(), args.begin(), args.end());
  const ProgramResult r = run_program(argv);
  if (r.exit_code != 0) throw std::runtime_error(command_failure("sbatch", r));
  const std::string id = trim(split(trim(r.out), ';').front());
  if (!all_digits(id)) {
    throw std::runtime_error(fmt::format("sbatch printed no job id (it printed '{}')", trim(r.out)));
  }
  return id;
}

std::vector<SlurmTaskState> parse_squeue(const std::string& out) {
  std::vector<SlurmTaskState> states;
  std::stringstream ss(out);
  std::string line;
  while (std::getline(ss, line)) {
    line = trim(line);
    if (line.empty()) continue;
    const auto f = split(line, '|');
    if (f.size() != 4 || !all_digits(f[0])) {
      throw std::runtime_error(fmt::format("cannot read the squeue line '{}' (expected JOB|TASK|STATE|REASON)", line));
    }
    SlurmTaskState s;
    s.array_job = f[0];
    s.task = f[1] == "N/A" ? -1 : parse_task(f[1], line);
    s.state = f[2];
    s.reason = f[3];
    states.push_back(std::move(s));
  }
  return states;
}

std::vector<SlurmTaskState> parse_sacct(const std::string& out) {
  std::vector<SlurmTaskState> states;
  std::stringstream ss(out);
  std::string line;
  while (std::getline(ss, line)) {
    line = trim(line);
    if (line.empty()) continue;
    const auto f = split(line, '|');
    if (f.size() < 2) throw std::runtime_error(fmt::format("cannot read the sacct line '{}' (expected JOBID|STATE)", line));
    const std::string& id = f[0];
    if (id.find('.') != std::string::npos) continue;  // a job step: 1234_5.batch
    const std::string state = split(f[1], ' ').front();  // "CANCELLED by 0"
    const auto us = id.find('_');
    const std::string job = id.substr(0, us);
    if (!all_digits(job)) throw std::runtime_error(fmt::format("cannot read the job id '{}' in the sacct line '{}'", id, line));
    if (us == std::string::npos) {
      states.push_back({job, -1, state, ""});
      continue;
    }
    std::string tasks = id.substr(us + 1);
    if (!tasks.empty() && tasks.front() == '[') {
      if (tasks.back() != ']') throw std::runtime_error(fmt::format("cannot read the task range in the sacct line '{}'", line));
      tasks = tasks.substr(1, tasks.size() - 2);
      if (const auto throttle = tasks.find('%'); throttle != std::string::npos) tasks.resize(throttle);
      for (const auto& range : split(tasks, ',')) {
        const auto dash = range.find('-');
        const int lo = parse_task(range.substr(0, dash), line);
        const int hi = dash == std::string::npos ? lo : parse_task(range.substr(dash + 1), line);
        for (int t = lo; t <= hi; ++t) states.push_back({job, t, state, ""});
      }
    } else {
      states.push_back({job, parse_task(tasks, line), state, ""});
    }
  }
  return states;
}

std::vector<SlurmTaskState> squeue_states(const std::vector<std::string>& jobs) {
  if (jobs.empty()) return {};
  // Not --jobs: squeue refuses the whole list when one job of it has left the queue.
  const ProgramResult r = run_program({"squeue", "--me", "--array", "--noheader", "--format=%F|%K|%T|%r"});
  if (r.exit_code != 0) throw std::runtime_error(command_failure("squeue", r));
  std::vector<SlurmTaskState> mine;
  for (auto& s : parse_squeue(r.out)) {
    if (std::find(jobs.begin(), jobs.end(), s.array_job) != jobs.end()) mine.push_back(std::move(s));
  }
  return mine;
}

std::optional<std::vector<SlurmTaskState>> sacct_states(const std::vector<std::string>& jobs) {
  if (jobs.empty()) return std::vector<SlurmTaskState>{};
  ProgramResult r;
  try {
    r = run_program({"sacct", "--noheader", "--parsable2", "--allocations", "--jobs=" + joined(jobs),
                     "--format=JobID,State"});
  } catch (const std::runtime_error&) {
    return std::nullopt;  // no sacct on this machine
  }
  if (r.exit_code != 0) return std::nullopt;  // accounting disabled
  return parse_sacct(r.out);
}

}  // namespace obsloc
