// The model reaches C++ by Pinocchio's own binary serialization
// (pinocchio.Model.saveToBinary into a serialization.StreamBuffer in Python),
// never by parsing a URDF here. The binary archive is exact and about ten
// times quicker to write and read than the text one (saveToString).
#include "model_io.hpp"

#include <sstream>

#include <boost/archive/binary_iarchive.hpp>
#include <pinocchio/serialization.hpp>

#include "kernel.hpp"

namespace flexarm_kernel {

void load_model(const std::string& bytes, pinocchio::Model& model) {
  try {
    std::istringstream is(bytes, std::ios::in | std::ios::binary);
    boost::archive::binary_iarchive archive(is);
    archive >> model;
  } catch (const std::exception& exc) {
    throw InputError(std::string("the model bytes are not a Pinocchio binary serialization: ") +
                     exc.what());
  }
}

std::string save_model(const pinocchio::Model& model) { return model.saveToString(); }

}  // namespace flexarm_kernel
