// The aislib Python module: one register_<area>() per area.
#include <pybind11/pybind11.h>
#include <torch/version.h>

#include <string>

#include "register.h"

namespace py = pybind11;

PYBIND11_MODULE(_aislib, m) {
  m.doc() = "aislib: AIS-BiLSTM motion in-betweening (C++/libtorch core)";
  m.attr("__torch_version__") = std::to_string(TORCH_VERSION_MAJOR) + "." +
                                std::to_string(TORCH_VERSION_MINOR) + "." +
                                std::to_string(TORCH_VERSION_PATCH);
  aislib::bindings::register_infer(m);
}
