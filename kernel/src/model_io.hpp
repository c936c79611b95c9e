// Pinocchio model (de)serialization, in a translation unit of its own.
#pragma once

#include <string>

#include <pinocchio/multibody/fwd.hpp>

namespace flexarm_kernel {

/// From the bytes of pinocchio.Model.saveToBinary (a boost binary archive).
void load_model(const std::string& bytes, pinocchio::Model& model);
/// Text serialization (saveToString), for checks.
std::string save_model(const pinocchio::Model& model);

}  // namespace flexarm_kernel
