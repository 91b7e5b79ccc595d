find_package(CLI11 REQUIRED)
# One program per figure group; each prints one "BENCH name value=... unit=..." line per figure
# (bench/run.sh runs them against the PyTorch reference in bench/reference).
foreach(name bench_model bench_train bench_infer bench_eval)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE aislib::aislib aislib_warnings CLI11::CLI11 fmt::fmt)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endforeach()
