// Pinocchio model (de)serialization, in a translation unit of its own.
#pragma once

#include <string>

#include <pinocchio/multibody/fwd.hpp>

namespace flexarm_kernel {

void load_model(const std::string& text, pinocchio::Model& model);
std::string save_model(const pinocchio::Model& model);

}  // namespace flexarm_kernel
