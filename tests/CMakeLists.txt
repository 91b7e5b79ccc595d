find_package(Catch2 2 REQUIRED)
include(Catch)
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/*.cpp)
add_executable(aislib_tests ${TEST_SOURCES})
# In a unity build (the ASan preset) the torch-free tests stay on their own: torch's glog would
# take Catch2's CHECK and change how Catch2 prints their values.
set_source_files_properties(cpp/main.cpp cpp/test_bvh.cpp cpp/test_core.cpp cpp/test_curves.cpp
                            cpp/support_curves.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
target_link_libraries(aislib_tests PRIVATE aislib::aislib aislib_warnings Catch2::Catch2 nlohmann_json::nlohmann_json)
# White-box tests of private kernels (models/bf16_panels.h) include them from the sources.
target_include_directories(aislib_tests PRIVATE ${PROJECT_SOURCE_DIR}/aislib/src)
# The checkout's paths only on support.cpp (testing::source_dir(), data_dir(), ais_binary()): as
# definitions on every test source they would make each checkout's objects miss ccache.
set_property(SOURCE cpp/support.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  AISLIB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  AISLIB_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  AIS_BINARY="$<$<TARGET_EXISTS:ais>:$<TARGET_FILE:ais>>")
set_source_files_properties(cpp/support.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
if(TARGET ais)
  add_dependencies(aislib_tests ais)
endif()
catch_discover_tests(aislib_tests
  PROPERTIES ENVIRONMENT "OPENBLAS_NUM_THREADS=1;AISLIB_LOG=warn")
