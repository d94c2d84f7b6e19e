// Links the installed core: one step of the model's VI from rest, at the middle of the
// configuration's plausibility bounds (a valid configuration for every shipped model).
#include <cstdio>

#include "model.hpp"

int main() {
  using virhc::ModelFacts;
  const virhc::ModelVi vi;  // the model's default parameters
  const virhc::Config q = 0.5 * (ModelFacts::plausible_min() + ModelFacts::plausible_max());
  virhc::State x, x_next;
  virhc::StepSolution w;
  if (vi.rest_state(q, &x) != virhc::Status::Ok) return 1;
  if (vi.step(x, virhc::rest_input(q), &x_next, &w) != virhc::Status::Ok) return 2;
  std::printf("virhc consumer: %s dt=%g nx=%d step ok\n", VIRHC_MODEL_NAME, vi.dt(), static_cast<int>(virhc::kNx));
  return 0;
}
