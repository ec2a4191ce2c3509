find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(obsloc_tests
  test_model.cpp
)
target_link_libraries(obsloc_tests PRIVATE obsloc_core GTest::gtest_main fmt::fmt obsloc_warnings)
gtest_discover_tests(obsloc_tests DISCOVERY_TIMEOUT 60)
