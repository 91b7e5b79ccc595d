#pragma once
// BVH reading and writing. Torch-free: values are plain doubles as they appear in the file.

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace aislib::io {

/// Deepest joint nesting the reader accepts; deeper files are a ParseError, not a stack overflow.
inline constexpr int kMaxBvhDepth = 1024;

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;  ///< index into BvhClip::joints, -1 for a root
  std::array<double, 3> offset{0, 0, 0};
  std::vector<BvhChannel> channels;  ///< 0, 3 or 6 channels (reader accepts 0..6), file order
  bool has_end_site = false;
  std::array<double, 3> end_site{0, 0, 0};
};

/// What to do when the MOTION section holds a different number of frame lines than "Frames:".
enum class FrameCountPolicy {
  kTrust,   ///< read exactly the frame lines present, warn if they differ from the header (default)
  kStrict,  ///< any mismatch is a ParseError
};

struct BvhReadOptions {
  FrameCountPolicy frame_count_policy = FrameCountPolicy::kTrust;
};

struct BvhClip {
  std::string name;                ///< file stem
  std::vector<BvhJoint> joints;    ///< depth-first file order; parents precede children
  double frame_time = 1.0 / 30.0;  ///< seconds per frame
  int num_frames = 0;
  /// Channel values, row-major [num_frames, num_channels()], in the file's units (degrees).
  std::vector<double> motion;

  int num_channels() const;
  /// Index of the first channel of joint j within a frame row.
  int channel_offset(int joint) const;
  double fps() const { return 1.0 / frame_time; }
  /// Index of the joint with this name, or -1.
  int find_joint(std::string_view name) const;
};

/// Parses BVH text; `source` names the file in errors ("file:line: expected ...") and its stem
/// becomes BvhClip::name. Throws core::ParseError on malformed text (see docs/io.md).
BvhClip parse_bvh(std::string_view text, const std::string& source,
                  const BvhReadOptions& options = {});
BvhClip read_bvh(const std::string& path, const BvhReadOptions& options = {});

/// Writes with tabs and LF, %.6f-style precision sufficient for 1e-4 round trips (trailing zeros
/// trimmed; frame time in shortest round-trip form). Throws core::DataError for a clip that cannot
/// be written: joints not in depth-first order, motion size mismatch, non-finite values.
std::string format_bvh(const BvhClip& clip);
void write_bvh(const BvhClip& clip, const std::string& path);

const char* to_string(BvhChannel channel);

}  // namespace aislib::io
