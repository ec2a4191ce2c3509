# tools/cli: the obsloc command line; tools/bench: the benchmarks; tools/python: the Python
# module obsloc; tools/scripts: set-up, main job, tests, fuzzing, static analysis, fault
# table, lcm-spy.
add_subdirectory(cli)
add_subdirectory(bench)
if(OBSLOC_PYTHON)
  add_subdirectory(python)
endif()
