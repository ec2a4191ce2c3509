# obsloc_control: the controller interface, the random baseline, the formation/tracking task,
# the observability NMPC. Ceres is private to it: its headers appear in no public header.
# The NMPC in parts: nmpc_problem (what is solved, no solver in it), nmpc_warm_start,
# nmpc_costs (the residuals), nmpc_ceres (the Ceres back end), nmpc (the controller).
# The swarm NMPC on the pair's parts: swarm_nmpc_costs (the pair residuals on the swarm's
# blocks, 8d between followers, J_O of the follower pairs and its soft minimum),
# swarm_nmpc_solver (its problem on Ceres or on stage_least_squares, the block-tridiagonal
# LM of block_tridiagonal), swarm_nmpc (the controller).
add_library(obsloc_control STATIC
  src/block_tridiagonal.cpp
  src/nmpc.cpp
  src/nmpc_ceres.cpp
  src/nmpc_costs.cpp
  src/nmpc_problem.cpp
  src/nmpc_warm_start.cpp
  src/random_controller.cpp
  src/safety_filter.cpp
  src/stage_least_squares.cpp
  src/swarm_nmpc.cpp
  src/swarm_nmpc_solver.cpp
  src/swarm_nmpc_costs.cpp
  src/swarm_random_controller.cpp
  src/task.cpp)
target_include_directories(obsloc_control PUBLIC include PRIVATE src)
target_link_libraries(obsloc_control PUBLIC obsloc_model obsloc_defaults PRIVATE Ceres::ceres obsloc_warnings)
