find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(fuzz)
add_subdirectory(layers)
# Every tests/test_*.cpp is part of the GoogleTest suite.
file(GLOB OBSLOC_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(obsloc_tests ${OBSLOC_TEST_SOURCES})
target_link_libraries(obsloc_tests PRIVATE obsloc_app obsloc_fuzz_targets GTest::gtest_main
  GTest::gmock fmt::fmt yaml-cpp obsloc_allocator obsloc_warnings)
target_compile_definitions(obsloc_tests PRIVATE OBSLOC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# The headers most cases include, parsed once per build (in the sanitizer build a case spends
# about 4 s of compiler time on them alone).
target_precompile_headers(obsloc_tests PRIVATE <gtest/gtest.h> <Eigen/Dense> <nlohmann/json.hpp>)
# White-box tests read private headers: the NMPC residuals (test_nmpc_costs.cpp, control) and
# the LCM messages (io, the only layer that sees them; the tests play the other end of a bus).
target_include_directories(obsloc_tests PRIVATE ${CMAKE_SOURCE_DIR}/core/control/src
                           ${CMAKE_SOURCE_DIR}/core/io/src)
target_link_libraries(obsloc_tests PRIVATE Ceres::ceres obsloc_lcmtypes)
gtest_discover_tests(obsloc_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# LABELS statistical: claims about numbers over many or long closed-loop trials (convergence
# counts over fixed seeds, NEES, quantiles, RMSE). Every ctest runs them; the sanitizer run
# (tools/scripts/test-sanitize.sh) leaves them out, because the other tests run the same code:
# with them left out, gcov counts no line of core/ or tools/ fewer (per template instance).
# The bank's restart is then run by BiasEkf.TheBankWithBiasStatesConvergesUnderOdometryBiases.
set(OBSLOC_STATISTICAL_TESTS
  Nmpc.ShiftedStatesKeepTheSingleIterationFromParkingInACorner
  Nmpc.FlownObservabilityBeatsTheRandomBaseline
  Nmpc.SafeDistanceHoldsFromAStartPointTwoMetresApart
  Nmpc.APairOutsideThePositionBoxFliesBackIntoIt
  Nmpc.CommandsDoNotAlternateBetweenControlSteps
  SwarmNmpc.ConvergesSoonerThanRandomAtThreeRobots
  FusionHorizon.TwoHundredMillisecondDelaysConvergeOnAFusionHorizon
  EkfBank.DefaultRestartRescuesACampaignTrialLostWithoutIt
  EkfBank.RestartsWhenTheInnovationsSayItIsLostAndConvergesAgain
  EkfBank.RestartsAfterTheGateLocksItOut
  EkfBank.DoesNotRestartOnConsistentData
  EkfBank.ConvergesFromTheZeroPriorOverSeeds
  EkfBank.GatedRangesOfAnNlosBurstDoNotRestartIt
  Ekf.NeesOverFiftySeededRunsIsInsideTheChiSquareBand
  Ekf.CovarianceStaysSymmetricPositiveDefiniteOverLongRuns
  BiasEkf.EstimatesWhatTheOdometryBiasesAddToTheRelativeMotion
  Swarm.JointBeatsStarFiltersOnTheSameAllPairsSchedule
  Faults/ModerateFault.EstimatorStillConverges/*)  # every configuration
# The discovered names exist only when ctest reads the tests file, so the labels are set there:
# a script run after it, over the list it defines (obsloc_tests_TESTS).
list(TRANSFORM OBSLOC_STATISTICAL_TESTS REPLACE "([.])" "\\\\\\1")
list(TRANSFORM OBSLOC_STATISTICAL_TESTS REPLACE "[*]$" ".*")
list(JOIN OBSLOC_STATISTICAL_TESTS "|" OBSLOC_STATISTICAL_RX)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/obsloc_tests_labels.cmake @ONLY CONTENT [=[
foreach(test IN LISTS obsloc_tests_TESTS)
  if(test MATCHES [[^(@OBSLOC_STATISTICAL_RX@)$]])
    set_tests_properties("${test}" PROPERTIES LABELS statistical)
  endif()
endforeach()
]=])
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES
  ${CMAKE_CURRENT_BINARY_DIR}/obsloc_tests_labels.cmake)

# The Python suites (analysis, CLI end-to-end) run with the project venv's pytest, one ctest
# entry per file so that `ctest -j` spreads them over the cores (the longest first: COST).
# They import this checkout's obsloc_analysis (PYTHONPATH), not the one the venv's editable
# install names (another worktree's, when the venv is shared).
set(OBSLOC_PYTEST ${OBSLOC_VENV}/bin/python -m pytest -q -p no:cacheprovider)
file(GLOB OBSLOC_PYTEST_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
foreach(py ${OBSLOC_PYTEST_FILES})
  get_filename_component(name ${py} NAME_WE)
  add_test(NAME pytest.${name} COMMAND ${OBSLOC_PYTEST} ${py} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(pytest.${name} PROPERTIES TIMEOUT 900 COST 100 LABELS pytest ENVIRONMENT
    "OBSLOC_BUILD_DIR=${CMAKE_BINARY_DIR};OBSLOC_LCMTYPES_PYTHON=${OBSLOC_LCMTYPES_PYTHON_DIR};PYTHONPATH=${CMAKE_SOURCE_DIR}/analysis/src")
  # The live suites run processes paced on the wall clock and count what they deliver: alone.
  if(name MATCHES "live")
    set_tests_properties(pytest.${name} PROPERTIES RUN_SERIAL TRUE)
  endif()
  # The Slurm suites each start a private one-node cluster (tests/slurm/one_node_slurm.sh, as
  # root): `ctest -L slurm` runs them alone.
  if(name MATCHES "slurm")
    set_tests_properties(pytest.${name} PROPERTIES LABELS "pytest;slurm")
  endif()
endforeach()
