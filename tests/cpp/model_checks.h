#pragma once
// The shared model checks every registered component must pass (test_models.cpp runs them for
// every head x encoder, test_sota.cpp for the state-of-the-art baselines' own configs).

#include <string>

#include "aislib/config/model_config.h"
#include "aislib/rig/masking.h"
#include "aislib/rig/schema.h"

namespace aislib::testing {

/// A tiny AIS-BiLSTM for tests that need some checkpoint: one Bi-LSTM layer of 8 per direction,
/// MLPs of depth 2 and width 16.
config::ModelConfig tiny_model_config();

/// Builds the model twice from `config` (seed 3) and checks on `batch`: p_pred [B, N, D] and
/// finite, diagnostics of the same shape and finite, a gradient on every parameter, the same
/// seed giving the same prediction, and save -> load predicting identically. `tag` names the
/// temporary checkpoint.
void check_model_contract(const config::ModelConfig& config, const rig::RigSchema& schema,
                          const rig::MaskedBatch& batch, const std::string& tag);

}  // namespace aislib::testing
