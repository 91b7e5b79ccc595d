find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 REQUIRED CONFIG)
# torch_python is not part of TORCH_LIBRARIES; it lets torch.Tensor cross the boundary without copies.
find_library(TORCH_PYTHON_LIBRARY torch_python
  HINTS ${TORCH_INSTALL_PREFIX}/lib /usr/lib/python3/dist-packages/torch/lib /usr/lib/x86_64-linux-gnu
  REQUIRED)
file(GLOB BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_aislib ${BINDING_SOURCES})
target_link_libraries(_aislib PRIVATE aislib::aislib ${TORCH_PYTHON_LIBRARY} nlohmann_json::nlohmann_json)

set(AISLIB_PYTHON_DIR ${PROJECT_BINARY_DIR}/python/aislib)
set_target_properties(_aislib PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${AISLIB_PYTHON_DIR})
# The pure-Python package is copied next to the extension so PYTHONPATH=build/python works.
file(GLOB PY_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/aislib/*.py ${PROJECT_SOURCE_DIR}/python/aislib/*.pyi)
add_custom_command(TARGET _aislib POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E make_directory ${AISLIB_PYTHON_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${PY_SOURCES} ${AISLIB_PYTHON_DIR})
