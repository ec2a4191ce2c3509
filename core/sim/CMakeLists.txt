# obsloc_sim: the two-robot simulator, the injected sensor faults, the trial metrics.
add_library(obsloc_sim STATIC
  src/faults.cpp
  src/metrics.cpp
  src/range_schedule.cpp
  src/simulator.cpp
  src/swarm_simulator.cpp)
target_include_directories(obsloc_sim PUBLIC include)
target_link_libraries(obsloc_sim PUBLIC obsloc_model obsloc_defaults PRIVATE obsloc_warnings)
