# Generate C++, Python and Java bindings of the obsloc messages with lcm-gen.
file(GLOB OBSLOC_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(gen ${CMAKE_CURRENT_BINARY_DIR})
set(cpp_headers "")
set(py_sources ${gen}/python/obsloc/__init__.py)
set(java_sources "")
foreach(f ${OBSLOC_LCM_FILES})
  get_filename_component(t ${f} NAME_WE)
  list(APPEND cpp_headers ${gen}/cpp/obsloc/${t}.hpp)
  list(APPEND py_sources ${gen}/python/obsloc/${t}.py)
  list(APPEND java_sources ${gen}/java/obsloc/${t}.java)
endforeach()

add_custom_command(
  OUTPUT ${cpp_headers} ${py_sources} ${java_sources}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen}/cpp ${gen}/python ${gen}/java
  COMMAND lcm-gen --cpp --cpp-std=c++11 --cpp-hpath ${gen}/cpp
                       --python --ppath ${gen}/python
                       --java --jpath ${gen}/java
                       ${OBSLOC_LCM_FILES}
  # A string length <= 0 must not decode (lcm-gen's C++ would read past the buffer).
  COMMAND ${CMAKE_COMMAND} -DDIR=${gen}/cpp/obsloc -P ${CMAKE_CURRENT_SOURCE_DIR}/patch_cpp_string_decode.cmake
  DEPENDS ${OBSLOC_LCM_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/patch_cpp_string_decode.cmake
  COMMENT "lcm-gen: obsloc messages (C++, Python, Java)")
add_custom_target(obsloc_lcmtypes_gen ALL DEPENDS ${cpp_headers} ${py_sources})

add_library(obsloc_lcmtypes INTERFACE)
add_dependencies(obsloc_lcmtypes obsloc_lcmtypes_gen)
target_include_directories(obsloc_lcmtypes SYSTEM INTERFACE ${gen}/cpp)
target_link_libraries(obsloc_lcmtypes INTERFACE lcm)
set(OBSLOC_LCMTYPES_PYTHON_DIR ${gen}/python CACHE INTERNAL "Generated Python LCM types")

# The types jar lets lcm-spy decode every obsloc channel field by field.
find_package(Java COMPONENTS Development)
if(Java_FOUND)
  include(UseJava)
  get_target_property(lcm_jar lcm-java JAR_FILE)
  add_jar(obsloc_lcmtypes_jar SOURCES ${java_sources} INCLUDE_JARS ${lcm_jar}
          OUTPUT_NAME obsloc_lcmtypes OUTPUT_DIR ${gen})
else()
  message(WARNING "No Java compiler: the lcm-spy types jar is not built")
endif()
