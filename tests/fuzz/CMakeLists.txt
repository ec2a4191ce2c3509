# Fuzz targets (docs/bad-input.md, "Robustness tooling").
#  - obsloc_fuzz_targets: the targets' functions, linked into obsloc_tests, which runs them on
#    the committed corpus/ and regressions/ inputs (tests/test_fuzz_inputs.cpp): every build.
#  - fuzz_<name>: libFuzzer executables, only with -DOBSLOC_FUZZ=ON (clang; tools/scripts/fuzz.sh).

# "Every obsloc LCM type": the list is made from lcmtypes/*.lcm, so a new type is fuzzed too.
file(GLOB OBSLOC_FUZZ_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/lcmtypes/*.lcm)
set(OBSLOC_FUZZ_LCM_INCLUDES "")
set(OBSLOC_FUZZ_LCM_TYPES "")
foreach(f ${OBSLOC_FUZZ_LCM_FILES})
  get_filename_component(t ${f} NAME_WE)
  string(APPEND OBSLOC_FUZZ_LCM_INCLUDES "#include \"obsloc/${t}.hpp\"\n")
  string(APPEND OBSLOC_FUZZ_LCM_TYPES "OBSLOC_FUZZ_LCM_TYPE(${t})\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fuzz_lcm_includes.inc
     CONTENT "// Generated from lcmtypes/*.lcm by tests/fuzz/CMakeLists.txt\n${OBSLOC_FUZZ_LCM_INCLUDES}")
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fuzz_lcm_types.inc
     CONTENT "// Generated from lcmtypes/*.lcm by tests/fuzz/CMakeLists.txt\n${OBSLOC_FUZZ_LCM_TYPES}")

set(OBSLOC_FUZZ_NAMES config flight_csv lcm_decode)

add_library(obsloc_fuzz_targets STATIC fuzz_config.cpp fuzz_flight_csv.cpp fuzz_lcm_decode.cpp)
target_include_directories(obsloc_fuzz_targets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_SOURCE_DIR}/core/io/src)
target_link_libraries(obsloc_fuzz_targets PUBLIC obsloc_io PRIVATE obsloc_lcmtypes obsloc_warnings)

if(OBSLOC_FUZZ)
  # Only the core sources the targets reach (config, flight log, messages and what they call;
  # a missing one is a link error of the fuzz build): the NMPC and observability sources are
  # Ceres-heavy and would take most of the fuzz build's time.
  set(OBSLOC_FUZZ_CORE_SOURCES io/src/atomic_file io/src/column_map io/src/config io/src/csv_cells
      io/src/event_log io/src/flight_log
      io/src/lcm_messages io/src/records io/src/stray_times io/src/swarm_flight_csv io/src/swarm_flight_log
      sim/src/faults sim/src/simulator model/src/rng control/src/task
      estimation/src/fusion_horizon estimation/src/ekf estimation/src/range_measurement
      model/src/relative_model model/src/range_model)
  list(TRANSFORM OBSLOC_FUZZ_CORE_SOURCES PREPEND ${CMAKE_SOURCE_DIR}/core/)
  list(TRANSFORM OBSLOC_FUZZ_CORE_SOURCES APPEND .cpp)
  add_library(obsloc_fuzz_core STATIC ${OBSLOC_FUZZ_CORE_SOURCES}
              ${CMAKE_BINARY_DIR}/core/io/default_config.cpp)
  foreach(layer model estimation control sim io)
    target_include_directories(obsloc_fuzz_core PUBLIC ${CMAKE_SOURCE_DIR}/core/${layer}/include)
  endforeach()
  target_include_directories(obsloc_fuzz_core PUBLIC ${CMAKE_SOURCE_DIR}/core/io/src)
  target_include_directories(obsloc_fuzz_core SYSTEM PUBLIC
    $<TARGET_PROPERTY:Ceres::ceres,INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(obsloc_fuzz_core
    PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json obsloc_lcmtypes obsloc_defaults
    PRIVATE yaml-cpp fmt::fmt obsloc_warnings)
  foreach(name ${OBSLOC_FUZZ_NAMES})
    add_executable(fuzz_${name} fuzz_${name}.cpp)
    target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                               ${CMAKE_CURRENT_BINARY_DIR})
    target_compile_definitions(fuzz_${name} PRIVATE OBSLOC_FUZZ_LIBFUZZER)
    target_link_libraries(fuzz_${name} PRIVATE obsloc_fuzz_core obsloc_warnings)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endforeach()
  list(TRANSFORM OBSLOC_FUZZ_NAMES PREPEND fuzz_ OUTPUT_VARIABLE OBSLOC_FUZZ_TARGETS)
  add_custom_target(fuzzers DEPENDS ${OBSLOC_FUZZ_TARGETS})
endif()
