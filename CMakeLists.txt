cmake_minimum_required(VERSION 3.22)
project(obsloc VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(OBSLOC_WERROR "Treat warnings in obsloc's own code as errors" ON)
option(OBSLOC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
set(OBSLOC_VENV "${CMAKE_SOURCE_DIR}/.venv" CACHE PATH "Project venv holding the lcm wheel")

# Warnings for the project's own targets (third-party headers are system includes).
add_library(obsloc_warnings INTERFACE)
target_compile_options(obsloc_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${OBSLOC_WERROR}>:-Werror>)
option(OBSLOC_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; see tools/scripts/fuzz.sh)" OFF)
# The Python module `obsloc` (tools/python, nanobind from the venv): not in the sanitizer and
# fuzz builds, whose instrumented code a plain Python cannot load. The core libraries go into
# it (a shared object) as well as into the programs, so they are compiled position-independent.
option(OBSLOC_PYTHON "Build the Python module obsloc (tools/python)" ON)
if(OBSLOC_SANITIZE OR OBSLOC_FUZZ)
  set(OBSLOC_PYTHON OFF)
endif()
if(OBSLOC_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()
if(OBSLOC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan, Eigen switches to its own aligned allocator; libceres (built without ASan)
  # frees with std::free. An out-of-line Eigen::internal::aligned_malloc of obsloc's objects
  # (any dynamic-size matrix) then serves libceres's calls too, and its blocks are freed
  # wrongly ("attempting free on address which was not malloc()-ed"). malloc is 16-byte
  # aligned here, ASan's too: keep Eigen on it, as libceres is.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(OBSLOC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "OBSLOC_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Coverage for libFuzzer everywhere (the fuzz_* executables add -fsanitize=fuzzer, the
  # driver); ASan + UBSan, every UBSan report fatal so libFuzzer keeps the input.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# --- Dependencies ------------------------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
# tcmalloc (gperftools) as the programs' allocator: Ceres 2.1 builds its preprocessed
# problem, evaluator and linear solver anew in every Solve, some 600 allocations per NMPC
# step; tcmalloc takes 18 % off a step (docs/benchmarks.md). Sanitizer and fuzz
# builds keep their own allocator.
option(OBSLOC_TCMALLOC "Link obsloc's programs against tcmalloc_minimal (gperftools)" ON)
add_library(obsloc_allocator INTERFACE)
if(OBSLOC_TCMALLOC AND NOT OBSLOC_SANITIZE AND NOT OBSLOC_FUZZ)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(TCMALLOC REQUIRED IMPORTED_TARGET libtcmalloc_minimal)
  target_link_libraries(obsloc_allocator INTERFACE PkgConfig::TCMALLOC)
endif()
# LCM comes from the lcm wheel in the project venv (C++ library, lcm-gen, lcm.jar).
file(GLOB OBSLOC_LCM_CMAKE_DIRS "${OBSLOC_VENV}/lib/python3*/site-packages/lib/lcm/cmake")
find_package(lcm 1.5 REQUIRED CONFIG HINTS ${OBSLOC_LCM_CMAKE_DIRS})

# Version string with the git revision, for trial metadata and campaign.json.
execute_process(COMMAND git describe --always --dirty --abbrev=12
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE OBSLOC_GIT_REV
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT OBSLOC_GIT_REV)
  set(OBSLOC_GIT_REV "unknown")
endif()

add_subdirectory(lcmtypes)
add_subdirectory(core)
add_subdirectory(tools)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
