// The model reaches C++ by Pinocchio's own text serialization
// (pinocchio.Model.saveToString in Python), never by parsing a URDF here.
#include "model_io.hpp"

#include <pinocchio/serialization.hpp>

#include "kernel.hpp"

namespace flexarm_kernel {

void load_model(const std::string& text, pinocchio::Model& model) {
  try {
    model.loadFromString(text);
  } catch (const std::exception& exc) {
    throw InputError(std::string("the model string is not a Pinocchio model serialization: ") +
                     exc.what());
  }
}

std::string save_model(const pinocchio::Model& model) { return model.saveToString(); }

}  // namespace flexarm_kernel
