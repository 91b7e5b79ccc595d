#pragma once
// One register function per area; module.cpp calls them in order.

#include <pybind11/pybind11.h>

namespace aislib::bindings {

void register_infer(pybind11::module_& m);  // aislib.infer (the in-betweening API of the add-ons)

}  // namespace aislib::bindings
