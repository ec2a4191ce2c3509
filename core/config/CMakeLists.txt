# obsloc_defaults: default.yaml as constants (obsloc/config/defaults.hpp, generated at build
# time), the one source of the parameter structs' initialisers. Header-only, below every layer.
add_executable(obsloc_generate_defaults generate_defaults.cpp)
target_link_libraries(obsloc_generate_defaults PRIVATE yaml-cpp fmt::fmt obsloc_warnings)
set(OBSLOC_DEFAULTS_DIR ${CMAKE_CURRENT_BINARY_DIR}/include)
set(OBSLOC_DEFAULTS_HEADER ${OBSLOC_DEFAULTS_DIR}/obsloc/config/defaults.hpp)
add_custom_command(
  OUTPUT ${OBSLOC_DEFAULTS_HEADER}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${OBSLOC_DEFAULTS_DIR}/obsloc/config
  COMMAND obsloc_generate_defaults ${CMAKE_CURRENT_SOURCE_DIR}/default.yaml ${OBSLOC_DEFAULTS_HEADER}
  DEPENDS obsloc_generate_defaults ${CMAKE_CURRENT_SOURCE_DIR}/default.yaml
  COMMENT "Generating obsloc/config/defaults.hpp from core/config/default.yaml")
add_custom_target(obsloc_defaults_header DEPENDS ${OBSLOC_DEFAULTS_HEADER})
add_library(obsloc_defaults INTERFACE)
target_include_directories(obsloc_defaults INTERFACE ${OBSLOC_DEFAULTS_DIR})
add_dependencies(obsloc_defaults obsloc_defaults_header)
