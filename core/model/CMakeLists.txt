# obsloc_model: the value types, eq. 1-3 (relative kinematics, range, prediction), f_O and
# the Lie-derivative observability matrix (eq. 5-6), the per-step measurements, the seeded
# random streams. Eigen, and Ceres' header-only Jet for the nested automatic derivatives of
# the observability matrix: no Ceres library, no solver.
add_library(obsloc_model STATIC
  src/observability.cpp
  src/range_model.cpp
  src/relative_model.cpp
  src/rng.cpp
  src/swarm.cpp)
target_include_directories(obsloc_model PUBLIC include)
target_include_directories(obsloc_model SYSTEM PUBLIC
  $<TARGET_PROPERTY:Ceres::ceres,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(obsloc_model PUBLIC Eigen3::Eigen PRIVATE obsloc_warnings)
