# obsloc_control: the controller interface, the random baseline, the formation/tracking task,
# the observability NMPC. Ceres is private to it: its headers appear in no public header.
add_library(obsloc_control STATIC
  src/nmpc.cpp
  src/nmpc_costs.cpp
  src/random_controller.cpp
  src/task.cpp)
target_include_directories(obsloc_control PUBLIC include PRIVATE src)
target_link_libraries(obsloc_control PUBLIC obsloc_model PRIVATE Ceres::ceres obsloc_warnings)
