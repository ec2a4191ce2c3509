# obsloc_core: the model, observability, EKF, simulator, controllers, metrics, config and
# the trial runner.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/config/default.yaml OBSLOC_DEFAULT_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/config/default.yaml)
configure_file(src/default_config.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_config.cpp @ONLY)
configure_file(include/obsloc/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/obsloc/version.hpp @ONLY)

add_library(obsloc_core STATIC
  src/campaign.cpp
  src/config.cpp
  src/controller_factory.cpp
  src/bias_ekf.cpp
  src/ekf.cpp
  src/fusion_horizon.cpp
  src/ekf_bank.cpp
  src/estimator_runner.cpp
  src/event_log.cpp
  src/faults.cpp
  src/flight_log.cpp
  src/live_nodes.cpp
  src/message_sink.cpp
  src/messages.cpp
  src/metrics.cpp
  src/nmpc.cpp
  src/nmpc_costs.cpp
  src/observability.cpp
  src/random_controller.cpp
  src/replay.cpp
  src/relative_model.cpp
  src/rng.cpp
  src/simulator.cpp
  src/task.cpp
  src/trial.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/default_config.cpp)
target_include_directories(obsloc_core PUBLIC include ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(obsloc_core
  PUBLIC Eigen3::Eigen Ceres::ceres nlohmann_json::nlohmann_json obsloc_lcmtypes
  PRIVATE yaml-cpp fmt::fmt obsloc_warnings)
