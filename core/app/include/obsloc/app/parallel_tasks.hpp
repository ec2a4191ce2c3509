// Independent tasks on a few threads: what runs a campaign's (or a sweep's) trials in parallel.
#pragma once

#include <cstddef>
#include <functional>

namespace obsloc {

// Calls task(i) once for every i in [0, count), in increasing order of start, on
// min(jobs, count) threads (jobs 0: one per core), the calling thread among them. After the
// first exception no further task starts; the running ones finish and it is rethrown.
void run_tasks_in_parallel(int jobs, std::size_t count,
                           const std::function<void(std::size_t)>& task);

}  // namespace obsloc
