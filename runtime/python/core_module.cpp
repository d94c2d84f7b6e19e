// virhc_core_<model>: this build's C++ core for Python -- the optimizer and its pieces, the
// firmware in process, and the model's VI (submodule vi). One firmware and one optimizer per module: static storage, as on a board.
#include "core_binding.hpp"
#include "vi_binding.hpp"
#include "virhc_model.h"

NB_MODULE(VIRHC_PY_MODULE, m) {
  m.doc() = "The virhc C++ core of model " VIRHC_MODEL_NAME " (hash " VIRHC_MODEL_HASH ")";
  m.attr("model") = VIRHC_MODEL_NAME;
  m.attr("model_hash") = VIRHC_MODEL_HASH;
  nanobind::module_ vi = m.def_submodule("vi", "the generated VI of the model");
  virhc_py::bind_vi(vi);
  virhc_py::bind_optimizer(m);
  virhc_py::bind_firmware(m);
}
