# libFuzzer targets (configure with clang and -DAISLIB_BUILD_FUZZ=ON; scripts/fuzz.sh does it).
#
# Only the code that reads untrusted files is compiled here, with coverage instrumentation and
# ASan + UBSan; the rest of the library (models, torch glue) comes from the release build's
# libaislib.a (AISLIB_FUZZ_BASE_LIB), whose copies of these sources are never linked because the
# instrumented objects already define every symbol they hold. This keeps a fuzz build to a handful
# of translation units instead of the whole library.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "AISLIB_BUILD_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++-14)")
endif()
set(AISLIB_FUZZ_BASE_LIB "${PROJECT_SOURCE_DIR}/build/aislib/libaislib.a" CACHE FILEPATH
    "Release libaislib.a that provides the uninstrumented rest of the library")
if(NOT EXISTS "${AISLIB_FUZZ_BASE_LIB}")
  message(FATAL_ERROR "AISLIB_FUZZ_BASE_LIB '${AISLIB_FUZZ_BASE_LIB}' does not exist: build the "
                      "release library first (scripts/build.sh, or cmake --build build --target aislib)")
endif()

set(src ${PROJECT_SOURCE_DIR}/aislib/src)
set(AISLIB_FUZZ_SOURCES
  ${src}/core/files.cpp ${src}/core/logging.cpp
  ${src}/io/bvh.cpp ${src}/io/curves.cpp
  ${src}/config/reader.cpp ${src}/config/paths.cpp ${src}/config/model_config.cpp
  ${src}/train/config.cpp
  ${src}/models/checkpoint.cpp ${src}/models/builder.cpp
  ${src}/rig/schema.cpp ${src}/rig/clip.cpp)
set(AISLIB_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g -O1)

add_library(aislib_fuzz_readers OBJECT ${AISLIB_FUZZ_SOURCES})
target_include_directories(aislib_fuzz_readers PUBLIC ${PROJECT_SOURCE_DIR}/aislib/include)
target_compile_options(aislib_fuzz_readers PRIVATE ${AISLIB_FUZZ_FLAGS})
target_compile_definitions(aislib_fuzz_readers PRIVATE AISLIB_VERSION="${PROJECT_VERSION}"
                           AISLIB_SOURCE_ROOT="${PROJECT_SOURCE_DIR}")
target_link_libraries(aislib_fuzz_readers PUBLIC ${TORCH_LIBRARIES} yaml-cpp spdlog::spdlog fmt::fmt
                      nlohmann_json::nlohmann_json Threads::Threads)

foreach(target bvh curves config checkpoint)
  add_executable(fuzz_${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_main.cpp)
  target_compile_definitions(fuzz_${target} PRIVATE AISLIB_FUZZ_TARGET="${target}")
  target_compile_options(fuzz_${target} PRIVATE ${AISLIB_FUZZ_FLAGS})
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${target} PRIVATE aislib_fuzz_readers ${AISLIB_FUZZ_BASE_LIB}
                        ${TORCH_LIBRARIES} yaml-cpp spdlog::spdlog fmt::fmt
                        nlohmann_json::nlohmann_json Threads::Threads)
endforeach()
