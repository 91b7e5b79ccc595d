#pragma once
// One register function per area; module.cpp calls them in order (types used by later areas are
// registered first, so that docstrings name them in Python terms). A new area adds its
// declaration here and one call in module.cpp; bindings/*.cpp is globbed by CMake.

#include <pybind11/pybind11.h>

namespace aislib::bindings {

void register_core(pybind11::module_& m);       // errors, logging, version
void register_geometry(pybind11::module_& m);   // aislib.geometry
void register_io(pybind11::module_& m);         // aislib.io
void register_rig(pybind11::module_& m);        // aislib.rig
void register_data(pybind11::module_& m);       // aislib.data
void register_schedules(pybind11::module_& m);  // aislib.schedules
void register_models(pybind11::module_& m);     // aislib.models
void register_eval(pybind11::module_& m);       // aislib.eval
void register_train(pybind11::module_& m);      // aislib.train
void register_infer(pybind11::module_& m);      // aislib.infer (the add-ons' in-betweening API)
void register_zoo(pybind11::module_& m);        // aislib.zoo (trained models by name)

}  // namespace aislib::bindings
