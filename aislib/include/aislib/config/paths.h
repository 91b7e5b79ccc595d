#pragma once
// Config values that name output paths. Torch-free.
//
// Output paths that a config names (run, experiment, scale and variant names) become folders
// under the directories given on the command line (--run-dir, --runs-dir, --results-dir), so
// they must be plain names: a config can never make aislib write outside those directories.

#include <string>

#include "aislib/config/reader.h"

namespace aislib::config {

/// Why `name` cannot be one component of an output path ("" if it can): empty, "." or "..", a
/// '/' or '\' (which would leave the folder, or make an absolute path), a control character, or
/// longer than 255 bytes.
std::string path_component_problem(const std::string& name);

/// Why `path` cannot be a relative output path ("" if it can): '/'-separated parts, each a plain
/// name by path_component_problem (so no leading '/', no '..', no empty part).
std::string relative_path_problem(const std::string& path);

/// Section::string for a value that becomes one output folder or file name (or, with `nested`, a
/// relative path of such names, like the experiment runner's "experiment/variant/seed0"): anything
/// else is recorded as an issue on `key` (and `fallback` returned).
std::string path_component(Section& section, const std::string& key, const std::string& fallback,
                           bool nested = false);

}  // namespace aislib::config
