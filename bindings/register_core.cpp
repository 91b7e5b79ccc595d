// Errors and logging. Every aislib::core::Error reaches Python as an aislib exception of its
// class (aislib.ConfigError, aislib.DataError, ...), so the module raises and never aborts.
#include <c10/util/Exception.h>

#include "aislib/config/reader.h"
#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/core/provenance.h"
#include "aislib/models/checkpoint.h"
#include "common.h"
#include "register.h"

namespace aislib::bindings {
namespace {

using core::ErrorClass;

struct Exceptions {
  PyObject* error = nullptr;
  PyObject* usage = nullptr;
  PyObject* parse = nullptr;
  PyObject* config = nullptr;
  PyObject* data = nullptr;
  PyObject* checkpoint = nullptr;
  PyObject* io = nullptr;
};
Exceptions g_exc;

PyObject* make_exception(py::module_& m, const char* name, const char* doc, PyObject* bases) {
  const std::string full = std::string("aislib.") + name;
  PyObject* type = PyErr_NewExceptionWithDoc(full.c_str(), doc, bases, nullptr);
  if (!type) throw py::error_already_set();
  Py_DECREF(bases);
  m.attr(name) = py::handle(type);  // the module keeps a reference
  return type;
}

PyObject* exception_for(ErrorClass c) {
  switch (c) {
    case ErrorClass::kUsage:
      return g_exc.usage;
    case ErrorClass::kParse:
      return g_exc.parse;
    case ErrorClass::kConfig:
      return g_exc.config;
    case ErrorClass::kData:
      return g_exc.data;
    case ErrorClass::kCheckpoint:
      return g_exc.checkpoint;
    case ErrorClass::kIo:
      return g_exc.io;
    case ErrorClass::kGeneric:
      break;
  }
  return g_exc.error;
}

/// Raises `type(message)` with extra attributes on the exception object.
void set_error(PyObject* type, const std::string& message, const py::dict& attrs = {}) {
  py::object exc = py::reinterpret_borrow<py::object>(type)(message);
  for (auto item : attrs) exc.attr(item.first) = item.second;
  PyErr_SetObject(type, exc.ptr());
}

void translate(std::exception_ptr p) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const config::ConfigError& e) {
    py::list issues;
    for (const auto& i : e.issues()) {
      py::dict d;
      d["path"] = i.path;
      d["line"] = i.line;
      d["message"] = i.message;
      issues.append(d);
    }
    py::dict attrs;
    attrs["source"] = e.source();
    attrs["issues"] = issues;
    set_error(g_exc.config, e.what(), attrs);
  } catch (const core::ParseError& e) {
    py::dict attrs;
    attrs["file"] = e.file();
    attrs["line"] = e.line();
    set_error(g_exc.parse, e.what(), attrs);
  } catch (const core::Error& e) {
    set_error(exception_for(e.error_class()), e.what());
  } catch (const c10::IndexError& e) {
    PyErr_SetString(PyExc_IndexError, e.what_without_backtrace());
  } catch (const c10::ValueError& e) {
    PyErr_SetString(PyExc_ValueError, e.what_without_backtrace());
  } catch (const c10::TypeError& e) {
    PyErr_SetString(PyExc_TypeError, e.what_without_backtrace());
  } catch (const c10::Error& e) {
    PyErr_SetString(PyExc_RuntimeError, e.what_without_backtrace());
  }
}

}  // namespace

void register_core(py::module_& m) {
  g_exc.error = make_exception(m, "Error", "Base class of aislib's errors.",
                               PyTuple_Pack(1, PyExc_RuntimeError));
  auto with_value = [&](const char* name, const char* doc) {
    return make_exception(m, name, doc, PyTuple_Pack(2, g_exc.error, PyExc_ValueError));
  };
  g_exc.usage = with_value("UsageError", "Invalid arguments (the CLI's exit code 2).");
  g_exc.parse =
      with_value("ParseError", "A malformed BVH, curve or YAML file; .file and .line say where.");
  g_exc.config = with_value(
      "ConfigError",
      "Invalid configuration values; .issues lists every problem (path, line, message).");
  g_exc.data =
      with_value("DataError", "Data that cannot be used (NaN/Inf, too short, dimension mismatch).");
  g_exc.checkpoint =
      make_exception(m, "CheckpointError", "An unreadable, corrupt or inconsistent checkpoint.",
                     PyTuple_Pack(1, g_exc.error));
  g_exc.io = make_exception(m, "IoError", "A missing file or folder, an unwritable path.",
                            PyTuple_Pack(2, g_exc.error, PyExc_OSError));
  py::register_local_exception_translator(translate);

  m.def(
      "set_log_level",
      [](const std::string& level) { core::set_log_level(core::parse_log_level(level)); },
      py::arg("level"),
      "Sets aislib's log level: trace, debug, info, warn, error or off (default: the AISLIB_LOG "
      "environment variable, else info).");
  m.def(
      "log_level",
      []() {
        const char* names[] = {"trace", "debug", "info", "warn", "error", "off"};
        return std::string(names[static_cast<int>(core::log_level())]);
      },
      "The current log level.");

  // Provenance lines of results files (the same as `ais run` writes), for Python-written ones.
  py::class_<core::Provenance>(m, "Provenance", "Where a results file comes from.")
      .def_readwrite("command", &core::Provenance::command)
      .def_readwrite("revision", &core::Provenance::revision)
      .def_readwrite("started", &core::Provenance::started)
      .def_readwrite("machine_start", &core::Provenance::machine_start)
      .def_readwrite("load_end", &core::Provenance::load_end)
      .def_readwrite("wall_seconds", &core::Provenance::wall_seconds);
  m.def("start_provenance", &core::start_provenance, py::arg("command"),
        "A Provenance for a job starting now: revision, time and machine filled in.");
  m.def("provenance_lines", &core::provenance_lines, py::arg("provenance"), py::arg("prefix") = "- ",
        "The provenance as lines `prefix key: value`: written by, revision, started, wall time, "
        "machine.");
  m.def(
      "load_average", [] { return core::machine_info().load1; },
      "The 1-minute load average (-1 when unknown), for Provenance.load_end.");
}

}  // namespace aislib::bindings
