# obsloc_python: the Python module `obsloc` (nanobind), a front end like the CLI on top of
# obsloc_app. Built as <build>/python/obsloc.<abi>.so with its stubs obsloc.pyi beside it;
# tools/scripts/setup.sh puts <build>/python on the venv's path. Two sources (they compile side
# by side) and nanobind's static library.
if(NOT Python_EXECUTABLE)
  set(Python_EXECUTABLE "${OBSLOC_VENV}/bin/python")
endif()
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE OBSLOC_NANOBIND_DIR OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE nb_rc)
if(NOT nb_rc EQUAL 0)
  message(FATAL_ERROR "nanobind is not installed in ${Python_EXECUTABLE}'s environment: "
    "run tools/scripts/setup.sh (analysis/requirements-build.txt), or -DOBSLOC_PYTHON=OFF")
endif()
find_package(nanobind CONFIG REQUIRED HINTS "${OBSLOC_NANOBIND_DIR}")

nanobind_add_module(obsloc_python NB_STATIC NB_SUPPRESS_WARNINGS module.cpp control_bindings.cpp)
set_target_properties(obsloc_python PROPERTIES OUTPUT_NAME obsloc
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(obsloc_python PRIVATE obsloc_app obsloc_warnings)
# The generated LCM Python types (package obsloc too): the module serves them (module.cpp).
target_compile_definitions(obsloc_python PRIVATE
  OBSLOC_LCMTYPES_PYTHON_DIR="${OBSLOC_LCMTYPES_PYTHON_DIR}")
add_custom_command(TARGET obsloc_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/obsloc.pyi
          ${CMAKE_BINARY_DIR}/python/obsloc.pyi)

# `cmake --build B --target obsloc_python_stubs`: regenerates tools/python/obsloc.pyi from the
# module (nanobind's stubgen); pytest.test_obsloc_module fails while the committed one differs.
add_custom_target(obsloc_python_stubs
  COMMAND "${Python_EXECUTABLE}" -m nanobind.stubgen -q -i ${CMAKE_BINARY_DIR}/python -m obsloc
          -o ${CMAKE_CURRENT_SOURCE_DIR}/obsloc.pyi
  DEPENDS obsloc_python VERBATIM)
