# obsloc_io: the configuration (the embedded core/config/default.yaml, YAML files), the LCM
# messages and event logs, the CSV flight logs: the only layer that reads or writes files and
# the only user of yaml-cpp and the generated LCM types.
set(OBSLOC_DEFAULT_CONFIG ${CMAKE_CURRENT_SOURCE_DIR}/../config/default.yaml)
file(READ ${OBSLOC_DEFAULT_CONFIG} OBSLOC_DEFAULT_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${OBSLOC_DEFAULT_CONFIG})
configure_file(src/default_config.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_config.cpp @ONLY)
add_library(obsloc_io STATIC
  src/atomic_file.cpp
  src/column_map.cpp
  src/config.cpp
  src/csv_cells.cpp
  src/estimates_csv.cpp
  src/json_file.cpp
  src/event_log.cpp
  src/flight_log.cpp
  src/lcm_bus.cpp
  src/lcm_messages.cpp
  src/message_sink.cpp
  src/records.cpp
  src/stray_times.cpp
  src/subprocess.cpp
  src/swarm_flight_csv.cpp
  src/swarm_flight_log.cpp
  src/swarm_records.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/default_config.cpp)
target_include_directories(obsloc_io PUBLIC include)
target_link_libraries(obsloc_io
  PUBLIC obsloc_estimation obsloc_control obsloc_sim nlohmann_json::nlohmann_json
  PRIVATE obsloc_lcmtypes yaml-cpp fmt::fmt obsloc_warnings)
