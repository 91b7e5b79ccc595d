find_package(CLI11 REQUIRED)
file(GLOB AIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ais/*.cpp)
add_executable(ais ${AIS_SOURCES})
target_link_libraries(ais PRIVATE aislib::aislib aislib_warnings CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
