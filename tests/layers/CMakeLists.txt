# The layers' direction, enforced by the build: each case is a source of one layer that
# includes a header of a layer above it (or a generated LCM type, or io's private message
# conversions, outside io); it is built by
# ctest and must fail to compile with "No such file" for exactly that header.
set(OBSLOC_LAYER_CASES
  "model:obsloc_model:obsloc/estimation/ekf.hpp"
  "model_lcm:obsloc_model:obsloc/range_t.hpp"
  "estimation:obsloc_estimation:obsloc/control/controller.hpp"
  "control:obsloc_control:obsloc/sim/simulator.hpp"
  "sim:obsloc_sim:obsloc/io/config.hpp"
  "sim_lcm:obsloc_sim:obsloc/odometry_t.hpp"
  "io:obsloc_io:obsloc/app/trial.hpp"
  "app_lcm:obsloc_app:obsloc/relative_estimate_t.hpp"
  "app_lcm_private:obsloc_app:lcm_messages.hpp")
foreach(case ${OBSLOC_LAYER_CASES})
  string(REPLACE ":" ";" parts ${case})
  list(GET parts 0 name)
  list(GET parts 1 layer)
  list(GET parts 2 header)
  set(src ${CMAKE_CURRENT_BINARY_DIR}/violation_${name}.cpp)
  file(CONFIGURE OUTPUT ${src} CONTENT "// A layer violation that must not compile.\n#include \"${header}\"\n")
  add_library(layer_violation_${name} OBJECT EXCLUDE_FROM_ALL ${src})
  target_link_libraries(layer_violation_${name} PRIVATE ${layer})
  add_test(NAME Layers.${name}CannotInclude
           COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target layer_violation_${name})
  string(REPLACE "." "\\." header_rx ${header})
  set_tests_properties(Layers.${name}CannotInclude PROPERTIES
    PASS_REGULAR_EXPRESSION "${header_rx}: No such file" RESOURCE_LOCK obsloc_build_dir)
endforeach()
