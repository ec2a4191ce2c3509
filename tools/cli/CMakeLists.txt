# obsloc: the CLI (CLI11), one source per group of subcommands.
add_executable(obsloc main.cpp cmd_campaign.cpp cmd_sweep.cpp live_commands.cpp cmd_node.cpp cmd_live.cpp cmd_replay.cpp)
target_link_libraries(obsloc PRIVATE obsloc_app CLI11::CLI11 fmt::fmt obsloc_allocator obsloc_warnings)
# `obsloc live --log`: the lcm wheel's native lcm-logger (its bin/ wrapper is a Python script
# that does not pass signals on cleanly).
file(GLOB OBSLOC_LCM_LOGGER "${OBSLOC_VENV}/lib/python3*/site-packages/bin/lcm-logger")
if(NOT OBSLOC_LCM_LOGGER)
  set(OBSLOC_LCM_LOGGER "${OBSLOC_VENV}/bin/lcm-logger")
endif()
target_compile_definitions(obsloc PRIVATE OBSLOC_LCM_LOGGER="${OBSLOC_LCM_LOGGER}")
