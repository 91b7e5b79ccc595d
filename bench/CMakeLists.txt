find_package(CLI11 REQUIRED)
add_executable(bench_model bench_model.cpp)
target_link_libraries(bench_model PRIVATE aislib::aislib aislib_warnings CLI11::CLI11 fmt::fmt)
