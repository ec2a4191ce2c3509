add_executable(obsloc obsloc_main.cpp campaign.cpp)
target_link_libraries(obsloc PRIVATE obsloc_core CLI11::CLI11 fmt::fmt obsloc_warnings)
