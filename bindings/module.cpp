// The aislib Python module: one register_<area>() per area (declared in register.h).
#include <pybind11/pybind11.h>
#include <torch/version.h>

#include <string>

#include "aislib/core/files.h"
#include "register.h"

namespace py = pybind11;

PYBIND11_MODULE(_aislib, m) {
  m.doc() = "aislib: AIS-BiLSTM motion in-betweening (C++/libtorch core)";
  m.attr("__torch_version__") = std::to_string(TORCH_VERSION_MAJOR) + "." +
                                std::to_string(TORCH_VERSION_MINOR) + "." +
                                std::to_string(TORCH_VERSION_PATCH);
  aislib::core::tune_allocator();
  namespace b = aislib::bindings;
  b::register_core(m);
  b::register_geometry(m);
  b::register_io(m);
  b::register_rig(m);
  b::register_data(m);
  b::register_schedules(m);
  b::register_models(m);
  b::register_eval(m);
  b::register_train(m);
  b::register_infer(m);
  b::register_zoo(m);
}
