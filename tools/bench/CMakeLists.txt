# obsloc_bench: NMPC solve times (CLI timing, one core) and the CasADi + IPOPT comparison.
add_executable(obsloc_bench obsloc_bench.cpp)
target_link_libraries(obsloc_bench PRIVATE obsloc_app CLI11::CLI11 fmt::fmt obsloc_allocator obsloc_warnings)
target_compile_definitions(obsloc_bench PRIVATE
  OBSLOC_BENCH_PYTHON="${OBSLOC_VENV}/bin/python"
  OBSLOC_BENCH_CASADI_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/casadi_ocp.py"
  OBSLOC_BENCH_CASADI_SWARM_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/casadi_swarm_ocp.py")

# obsloc_microbench: Google Benchmark timings of f_O, the EKF, the bank and one NMPC step.
find_package(benchmark REQUIRED)
add_executable(obsloc_microbench obsloc_microbench.cpp)
target_link_libraries(obsloc_microbench PRIVATE obsloc_app benchmark::benchmark obsloc_allocator obsloc_warnings)
