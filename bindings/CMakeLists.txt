find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 REQUIRED CONFIG)
# torch_python is not part of TORCH_LIBRARIES; it lets torch.Tensor cross the boundary without copies.
find_library(TORCH_PYTHON_LIBRARY torch_python
  HINTS ${TORCH_INSTALL_PREFIX}/lib /usr/lib/python3/dist-packages/torch/lib /usr/lib/x86_64-linux-gnu
  REQUIRED)
file(GLOB BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# NO_EXTRAS: no LTO (linking the heavy torch TUs with LTO takes minutes on 2 cores).
pybind11_add_module(_aislib NO_EXTRAS ${BINDING_SOURCES})
target_link_libraries(_aislib PRIVATE aislib::aislib ${TORCH_PYTHON_LIBRARY} nlohmann_json::nlohmann_json)

set(AISLIB_PYTHON_DIR ${PROJECT_BINARY_DIR}/python/aislib)
set_target_properties(_aislib PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${AISLIB_PYTHON_DIR})
# The pure-Python package is copied next to the extension so PYTHONPATH=build/python works.
file(GLOB PY_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/aislib/*.py ${PROJECT_SOURCE_DIR}/python/aislib/*.pyi
  ${PROJECT_SOURCE_DIR}/python/aislib/py.typed)
# A custom target runs on every build, so edited .py/.pyi files are copied without a relink.
add_custom_target(aislib_python_files
  COMMAND ${CMAKE_COMMAND} -E make_directory ${AISLIB_PYTHON_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${PY_SOURCES} ${AISLIB_PYTHON_DIR})
add_dependencies(_aislib aislib_python_files)
# For `pip install --no-deps --no-build-isolation build/python` (docs/python.md).
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml.in ${PROJECT_BINARY_DIR}/python/pyproject.toml @ONLY)

# The C++ side of the Python parity tests (tests/python/test_bindings_checkpoint.py): a checkpoint's
# forward without the Python module.
add_executable(aislib_forward ${CMAKE_CURRENT_SOURCE_DIR}/tools/forward_check.cpp)
target_link_libraries(aislib_forward PRIVATE aislib::aislib aislib_warnings nlohmann_json::nlohmann_json)
add_dependencies(_aislib aislib_forward)
