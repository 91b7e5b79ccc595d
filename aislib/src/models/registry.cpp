#include "aislib/models/registry.h"

#include <algorithm>
#include <cctype>
#include <mutex>

#include "aislib/models/ais_head.h"
#include "aislib/models/bilstm_encoder.h"
#include "aislib/models/citl.h"
#include "aislib/models/condmdi.h"
#include "aislib/models/delta_interpolator.h"
#include "aislib/models/direct_head.h"
#include "aislib/models/fixed_gate_head.h"
#include "aislib/models/identity_encoder.h"
#include "aislib/models/interp_offset_head.h"
#include "aislib/models/interp_only_head.h"
#include "aislib/models/linear6d_offset_head.h"
#include "aislib/models/previous_offset_head.h"
#include "aislib/models/slerp_offset_head.h"
#include "aislib/models/transformer_encoder.h"

namespace aislib::models {

std::string to_lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

namespace {

// The config -> options translation of each encoder lives here, next to its registration.
std::shared_ptr<Encoder> build_bilstm(const config::EncoderConfig& c, int64_t input_dim) {
  return std::make_shared<BiLstmEncoderImpl>(BiLstmEncoderOptions(input_dim)
                                                 .hidden(c.bilstm.hidden)
                                                 .layers(c.bilstm.layers)
                                                 .dropout(c.bilstm.dropout)
                                                 .input_projection(c.bilstm.input_projection));
}

std::shared_ptr<Encoder> build_transformer(const config::EncoderConfig& c, int64_t input_dim) {
  const auto& t = c.transformer;
  return std::make_shared<TransformerEncoderImpl>(
      TransformerEncoderOptions(input_dim)
          .width(t.width)
          .layers(t.layers)
          .heads(t.heads)
          .feedforward(t.feedforward)
          .dropout(t.dropout)
          .positions(t.positions == "learned" ? PositionEncoding::kLearned
                                              : PositionEncoding::kSinusoidal)
          .max_length(t.max_length)
          .gelu(t.activation == "gelu"));
}

std::shared_ptr<Encoder> build_delta_interpolator(const config::EncoderConfig& c,
                                                  int64_t input_dim) {
  const auto& d = c.delta_interpolator;
  return std::make_shared<DeltaInterpolatorImpl>(DeltaInterpolatorOptions(input_dim)
                                                     .width(d.width)
                                                     .blocks(d.blocks)
                                                     .heads(d.heads)
                                                     .mlp_layers(d.mlp_layers)
                                                     .dropout(d.dropout)
                                                     .embedding_dim(d.embedding_dim)
                                                     .table_size(d.table_size));
}

std::shared_ptr<Encoder> build_citl(const config::EncoderConfig& c, int64_t input_dim) {
  const auto& t = c.citl;
  return std::make_shared<CitlImpl>(CitlOptions(input_dim)
                                        .width(t.width)
                                        .heads(t.heads)
                                        .encoder_layers(t.encoder_layers)
                                        .generator_layers(t.generator_layers)
                                        .decoder_layers(t.decoder_layers)
                                        .feedforward(t.feedforward)
                                        .dropout(t.dropout)
                                        .max_distance(t.max_distance)
                                        .decoder_conv(t.decoder_conv));
}

template <typename HeadImpl>
HeadBuilder head_builder() {
  return [](const HeadOptions& o) { return std::make_shared<HeadImpl>(o); };
}

void register_builtin_encoders(EncoderRegistry& r) {
  r.add("bilstm", "multi-layer bidirectional LSTM (paper)", build_bilstm);
  r.add("transformer", "Transformer encoder with a key-padding mask", build_transformer);
  r.add("delta_interpolator", "Delta-Interpolator Transformer (Oreshkin et al. 2022)",
        build_delta_interpolator);
  r.add("citl", "CITL keyframe encoder + token generator + decoder (Mo et al. 2023)", build_citl);
  r.add("identity", "h = S0 (for the diffusion head)",
        [](const config::EncoderConfig&, int64_t input_dim) {
          return std::make_shared<IdentityEncoderImpl>(input_dim);
        });
}

void register_builtin_heads(HeadRegistry& r) {
  r.add("ais", "adaptive interpolation-synthesis (paper)", head_builder<AisHeadImpl>());
  r.add("direct", "direct synthesis: p_synth", head_builder<DirectHeadImpl>());
  r.add("slerp_offset", "quaternion SLERP at w + offset", head_builder<SlerpOffsetHeadImpl>());
  r.add("linear6d_offset", "linear 6D interpolation at w + offset",
        head_builder<Linear6dOffsetHeadImpl>());
  r.add("previous_offset", "previous keypose + offset", head_builder<PreviousOffsetHeadImpl>());
  r.add("interp_only", "learned interpolation only", head_builder<InterpOnlyHeadImpl>());
  r.add("interp_offset", "learned interpolation + synthesis", head_builder<InterpOffsetHeadImpl>());
  r.add("fixed_gate", "0.5 learned interpolation + 0.5 synthesis",
        head_builder<FixedGateHeadImpl>());
  r.add("condmdi", "conditional diffusion, 1-D U-Net, x0 prediction (Cohan et al. 2024)",
        head_builder<CondMdiHeadImpl>());
}

}  // namespace

EncoderRegistry& encoder_registry() {
  static EncoderRegistry registry("encoder");
  static std::once_flag once;
  std::call_once(once, [] { register_builtin_encoders(registry); });
  return registry;
}

HeadRegistry& head_registry() {
  static HeadRegistry registry("head");
  static std::once_flag once;
  std::call_once(once, [] { register_builtin_heads(registry); });
  return registry;
}

}  // namespace aislib::models
