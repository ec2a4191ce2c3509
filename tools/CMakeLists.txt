add_executable(obsloc obsloc_main.cpp campaign.cpp live_commands.cpp nodes.cpp live.cpp replay.cpp)
target_link_libraries(obsloc PRIVATE obsloc_core CLI11::CLI11 fmt::fmt obsloc_allocator obsloc_warnings)
# `obsloc live --log`: the lcm wheel's native lcm-logger (its bin/ wrapper is a Python script
# that does not pass signals on cleanly).
file(GLOB OBSLOC_LCM_LOGGER "${OBSLOC_VENV}/lib/python3*/site-packages/bin/lcm-logger")
if(NOT OBSLOC_LCM_LOGGER)
  set(OBSLOC_LCM_LOGGER "${OBSLOC_VENV}/bin/lcm-logger")
endif()
target_compile_definitions(obsloc PRIVATE OBSLOC_LCM_LOGGER="${OBSLOC_LCM_LOGGER}")

# obsloc_bench: NMPC solve times (CLI timing, one core) and the CasADi + IPOPT comparison.
add_executable(obsloc_bench obsloc_bench.cpp)
target_link_libraries(obsloc_bench PRIVATE obsloc_core CLI11::CLI11 fmt::fmt obsloc_allocator obsloc_warnings)
target_compile_definitions(obsloc_bench PRIVATE
  OBSLOC_BENCH_PYTHON="${OBSLOC_VENV}/bin/python"
  OBSLOC_BENCH_CASADI_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/bench/casadi_ocp.py")

# obsloc_microbench: Google Benchmark timings of f_O, the EKF, the bank and one NMPC step.
find_package(benchmark REQUIRED)
add_executable(obsloc_microbench obsloc_microbench.cpp)
target_link_libraries(obsloc_microbench PRIVATE obsloc_core benchmark::benchmark obsloc_allocator obsloc_warnings)
