#pragma once
// Crash-safe file writing. Torch-free.

#include <string>

namespace aislib::core {

/// Writes `bytes` to a temporary file beside `path`, fsyncs it, renames it over `path` and fsyncs
/// the folder: a crash or a full disk leaves either the old file or the new one, never a mix.
/// Throws IoError naming the path (the temporary file is removed).
void write_file_atomic(const std::string& path, const std::string& bytes);

/// fsync of a file or folder; throws IoError.
void fsync_path(const std::string& path);

/// Points the symlink `link` at `target` atomically (a new link renamed over the old one).
void replace_symlink(const std::string& link, const std::string& target);

}  // namespace aislib::core

namespace aislib::core {
/// Keeps large tensor buffers in the heap between steps (glibc's defaults unmap and re-fault them
/// every step, which made a paper-shape training step 10-20x slower; see docs/performance.md).
/// Process-wide; called by the CLI and the Python module at start-up.
void tune_allocator();
/// One malloc arena for every thread that allocates from now on. A thread's own arena grows in
/// 64 MiB heaps and unmaps a heap as soon as it empties, so a training step's large buffers came
/// back as fresh pages (page faults) every step. Single-arena costs some lock contention where
/// several threads allocate (STL1 + NPSS over 1 h: about 5 % slower), so only training calls it:
/// `ais train` and bench_train, before their threads start.
void use_single_malloc_arena();
}  // namespace aislib::core
