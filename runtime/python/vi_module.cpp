// virhc_vi_<model>: one model's generated VI alone (no C++ core), for every model a build
// compiles (the core, built for one model, is in virhc_core_<model>).
#include "vi_binding.hpp"

NB_MODULE(VIRHC_PY_MODULE, m) {
  m.doc() = "The generated VI of one model (C99, CasADi), for tests and benchmarks";
  virhc_py::bind_vi(m);
}
