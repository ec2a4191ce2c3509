# obsloc_estimation: the relative EKF (eq. 3-4), the bias-augmented EKF, the bank against the
# mirror ambiguity, the delayed fusion horizon.
add_library(obsloc_estimation STATIC
  src/bearing_measurement.cpp
  src/bias_ekf.cpp
  src/calibrating_ekf.cpp
  src/ekf.cpp
  src/ekf_bank.cpp
  src/estimator_runner.cpp
  src/fusion_horizon.cpp
  src/joint_swarm_estimator.cpp
  src/range_measurement.cpp
  src/sensor_calibration.cpp
  src/star_swarm_estimator.cpp
  src/swarm_estimator.cpp)
target_include_directories(obsloc_estimation PUBLIC include)
target_link_libraries(obsloc_estimation PUBLIC obsloc_model obsloc_defaults PRIVATE obsloc_warnings)
