# obsloc_app: what runs the layers below: the in-process trial, campaigns, replay of
# recordings, the estimator on a message clock, the live nodes, the controller factory.
configure_file(include/obsloc/app/version.hpp.in
  ${CMAKE_CURRENT_BINARY_DIR}/include/obsloc/app/version.hpp @ONLY)
add_library(obsloc_app STATIC
  src/campaign.cpp
  src/clock_jump_guard.cpp
  src/controller_factory.cpp
  src/directory_lock.cpp
  src/failsafe_timer.cpp
  src/live_node_parts.cpp
  src/live_nodes.cpp
  src/parallel_tasks.cpp
  src/plausibility.cpp
  src/recording_metrics.cpp
  src/replay.cpp
  src/run_meta.cpp
  src/swarm_controller_runner.cpp
  src/swarm_live_nodes.cpp
  src/slurm_client.cpp
  src/sweep.cpp
  src/sweep_definition.cpp
  src/sweep_slurm.cpp
  src/sweep_status.cpp
  src/sweep_table.cpp
  src/swarm_replay.cpp
  src/swarm_tally.cpp
  src/swarm_trial.cpp
  src/trial.cpp
  src/trial_tally.cpp)
target_include_directories(obsloc_app PUBLIC include ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(obsloc_app PUBLIC obsloc_io PRIVATE fmt::fmt obsloc_warnings)
