# One folder per area; each area's sources live in src/<area>/ and its headers in include/aislib/<area>/.
file(GLOB_RECURSE AISLIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(aislib ${AISLIB_SOURCES})
add_library(aislib::aislib ALIAS aislib)
if(OpenMP_CXX_FOUND)
  target_link_libraries(aislib PUBLIC OpenMP::OpenMP_CXX)
else()
  message(WARNING "OpenMP not found: aislib's own parallel loops will run on one thread")
endif()
target_include_directories(aislib PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
# The BLAS torch itself loads (Debian's alternative, OpenBLAS): the Bi-LSTM calls it directly.
find_library(AISLIB_BLAS_LIBRARY NAMES libblas.so.3 blas REQUIRED)
# oneDNN, which libtorch links too: its bf16 x bf16 -> f32 GEMM serves train.precision: bf16.
find_library(AISLIB_DNNL_LIBRARY NAMES libdnnl.so.2 dnnl REQUIRED)
target_link_libraries(aislib
  PUBLIC ${TORCH_LIBRARIES} Threads::Threads ${AISLIB_BLAS_LIBRARY} ${AISLIB_DNNL_LIBRARY}
  PRIVATE aislib_warnings yaml-cpp spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(aislib PRIVATE AISLIB_VERSION="${PROJECT_VERSION}")
# The checkout's path only where it is read (git revision in run metadata): a definition on every
# source would make each checkout's objects miss ccache (CCACHE_BASEDIR rewrites paths, not macros).
set_property(SOURCE src/core/provenance.cpp APPEND PROPERTY COMPILE_DEFINITIONS
             AISLIB_SOURCE_ROOT="${PROJECT_SOURCE_DIR}")
set_target_properties(aislib PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The LSTM cell's and the AIS blend's clamps only vectorise without trapping math (no code here
# reads FP exceptions).
set_source_files_properties(src/models/bilstm_encoder.cpp src/models/ais_head.cpp
                            PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
# The fused Adam's sqrt only vectorises when it need not set errno.
set_source_files_properties(src/train/optimizer.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
if(AISLIB_SANITIZE)
  target_link_libraries(aislib PUBLIC aislib_warnings)
endif()
if(AISLIB_PCH)
  target_precompile_headers(aislib PRIVATE <torch/torch.h>)
endif()
