#pragma once
// The model section of a YAML config as a plain, validated struct. Torch-free. The struct never
// reaches a module: aislib/models/builder.h turns it into module options. Defaults follow the
// paper where it says something (Bi-LSTM, 2 layers, 256 hidden units per direction, AIS head);
// every other default is our choice, documented in docs/models.md.

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "aislib/config/reader.h"

namespace aislib::config {

/// The MLPs of every head (MLP^alpha, MLP^synth, MLP^beta, offsets) share these settings.
struct MlpConfig {
  int64_t depth = 2;    ///< number of linear layers (1 = a single linear map)
  int64_t width = 256;  ///< width of the hidden layers
  std::string activation =
      "leaky_relu";      ///< see models::mlp_activation_names(); docs/models.md says why not relu
  double dropout = 0.0;  ///< after each hidden activation
};

struct BiLstmConfig {
  int64_t layers = 2;            ///< paper
  int64_t hidden = 256;          ///< per direction (paper); H = 2 * hidden
  double dropout = 0.0;          ///< between LSTM layers
  int64_t input_projection = 0;  ///< 0: S0 feeds the LSTM; else a linear map D+1 -> this first
};

struct TransformerConfig {
  int64_t layers = 4;
  int64_t heads = 8;
  int64_t width = 256;  ///< model width, H
  int64_t feedforward = 1024;
  double dropout = 0.1;
  std::string positions = "sinusoidal";  ///< sinusoidal | learned
  int64_t max_length = 1024;             ///< learned positions only: the longest sequence
  std::string activation = "relu";       ///< relu | gelu
};

/// Δ-Interpolator (Oreshkin et al. 2022); defaults are the original sizes.
struct DeltaInterpolatorConfig {
  int64_t width = 1024;        ///< token width (the input is projected to it)
  int64_t blocks = 6;          ///< residual attention + MLP blocks
  int64_t heads = 8;           ///< attention heads (divide width)
  int64_t mlp_layers = 3;      ///< linear layers of each block's residual MLP
  double dropout = 0.2;        ///< in the residual MLPs and the attention
  int64_t embedding_dim = 32;  ///< frame-index and gap-length embeddings
  int64_t table_size = 256;    ///< rows of both embedding tables (larger values are clamped)
};

/// CITL (Mo et al. 2023): keyframe encoder, intermediate-token generator, decoder.
struct CitlConfig {
  int64_t width = 512;
  int64_t heads = 8;             ///< divide width
  int64_t encoder_layers = 8;    ///< keyframe encoder
  int64_t generator_layers = 8;  ///< intermediate-token generator
  int64_t decoder_layers = 8;    ///< decoder
  int64_t feedforward = 2048;    ///< hidden width of every feed-forward block
  double dropout = 0.1;
  int64_t max_distance = 128;  ///< relative positions are clipped to [-max_distance, max_distance]
  int64_t decoder_conv = 0;    ///< temporal conv kernel around the decoder (0: none; odd)
};

struct EncoderConfig {
  std::string name = "bilstm";    ///< a registered encoder (models::encoder_registry())
  BiLstmConfig bilstm;            ///< used when name = bilstm
  TransformerConfig transformer;  ///< used when name = transformer
  DeltaInterpolatorConfig delta_interpolator;  ///< used when name = delta_interpolator
  CitlConfig citl;                             ///< used when name = citl
};

/// CondMDI's diffusion head (Cohan et al. 2024): a 1-D U-Net denoiser predicting x0 under a
/// cosine schedule, classifier-free guidance on the keyposes, DDPM or DDIM sampling.
struct DiffusionConfig {
  int64_t width = 512;                              ///< base channels of the U-Net
  std::vector<int64_t> multipliers = {2, 2, 2, 2};  ///< channels per level = width * multiplier
  int64_t groups = 32;             ///< group norm groups (divide every level's channels)
  double dropout = 0.1;            ///< inside the residual blocks
  int64_t diffusion_steps = 1000;  ///< T of the cosine schedule
  std::string sampler = "ddpm";    ///< ddpm | ddim (deterministic, eta = 0)
  int64_t sample_steps = 1000;     ///< evenly respaced steps used to sample (<= T)
  double guidance = 2.5;           ///< classifier-free guidance scale (1 = none)
  double uncond_prob = 0.1;        ///< training: the keyposes are dropped this often
  int64_t seed = 0;                ///< the sampler's noise (sampling is deterministic)
};

struct HeadConfig {
  std::string name = "ais";  ///< a registered head (models::head_registry())
  MlpConfig mlp;
  /// ais, interp_only, interp_offset: alpha = sigmoid(MLP^alpha(h) + logit(w_t)), with the last
  /// layers of MLP^alpha, MLP^beta (bias -4) and the offset MLP zero at initialisation, so the head
  /// starts at linear interpolation between the keyposes (alpha = w_t; beta ~ 0.02 or offset 0).
  /// Not in the paper (its alpha has no prior); off by default. Other heads refuse it.
  bool interpolation_prior = false;
  /// ais only. "absolute" (the paper): p_synth = MLP^synth(h). "residual": p_synth = p_interp +
  /// MLP^synth(h), so p_pred = p_interp + beta (MLP^synth(h)): the synthesis path is a gated offset
  /// from the learned interpolation; with interpolation_prior its last layer is zero and beta
  /// starts at 0.5 (bias 0), so the head still starts at linear interpolation. Not in the paper.
  std::string synthesis = "absolute";
  /// ais, interp_only, interp_offset. "linear" (the paper): p_interp = (1 - alpha) p_prev +
  /// alpha p_next. "spline": p_interp adds the spline baseline's offset from linear interpolation
  /// (eval::spline, auto tangents, minus the linear interpolation at w_t), so that with
  /// interpolation_prior the head starts at the spline baseline and alpha still retimes between
  /// the keyposes. For keys as an animator sets them, whose in-betweens a DCC draws as splines.
  /// "spline_incoming": the same with each key's incoming secant as its tangent
  /// (eval::spline_incoming): after LaFAN1's context frames, the context's velocity.
  /// "spline_blender": Blender's AUTO_CLAMPED Bezier (eval::spline_blender), the in-betweens of
  /// keys set in Blender with its default handles. Not in the paper.
  std::string interpolation = "linear";
  /// ais, with a spline interpolation path: scale the spline's offset from linear interpolation
  /// per frame and dimension by gamma = 1 + MLP^gamma(h), its last layer zero at initialisation
  /// (gamma = 1), so that the head can keep the spline where it helps (short transitions) and
  /// fall back towards linear interpolation where it does not. Not in the paper.
  bool spline_gate = false;
  DiffusionConfig condmdi;  ///< used when name = condmdi
};

/// Where the pose layout (D, which slots are 6D rotations) comes from when no dataset gives it:
/// either a rig schema JSON file (RigSchema::to_json), or a synthetic layout of `rotations` 6D
/// blocks, then `translations` and `scales` 3-vectors, then `scalars` single values.
struct RigConfig {
  std::string schema_file;  ///< resolved against the config file's folder; "" = none
  int64_t rotations = 0;
  int64_t translations = 0;
  int64_t scales = 0;
  int64_t scalars = 0;

  bool empty() const {
    return schema_file.empty() && rotations + translations + scales + scalars == 0;
  }
  int64_t synthetic_pose_dim() const {
    return 6 * rotations + 3 * (translations + scales) + scalars;
  }
};

struct ModelConfig {
  RigConfig rig;
  EncoderConfig encoder;
  HeadConfig head;
  /// Writes the input keyposes back into p_pred at key frames (exact keypose fidelity).
  bool enforce_keyposes = true;
  /// Two time features appended to S0 for the encoder: w_t (the position between the surrounding
  /// keyposes) and log(1 + r(t) - l(t)) / 4 (the gap's length). Not in the paper (S0 = [pose or 0,
  /// mask]); off by default.
  bool time_features = false;
  /// Re-centre every window's translation slots on their mean over its keyposes before the
  /// network, and shift the prediction back (CITL's re-centring on the mean keyframe root;
  /// models::ModelOptions::recentred). Off by default (the paper's S0 is root-relative to frame 0).
  bool recentre = false;
};

/// The names a model config may choose from (filled from the registries by the models layer,
/// so that this reader stays independent of it).
struct ModelChoices {
  std::vector<std::string> encoders;
  std::vector<std::string> heads;
  std::vector<std::string> activations;
};

/// Reads the `model` section (all keys optional, defaults above); issues go to the section's
/// Diagnostics. Calls finish() on every section it reads.
ModelConfig read_model_config(Section model, const ModelChoices& choices);

/// The config as JSON, every field written (the one writer; read back with read_model_config on
/// Document::from_string(json.dump())).
nlohmann::json to_json(const ModelConfig& config);

}  // namespace aislib::config
