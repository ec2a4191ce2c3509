#include <gtest/gtest.h>
#include "obsloc/observability.hpp"
TEST(Model, Compiles) { SUCCEED(); }
