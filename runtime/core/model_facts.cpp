#include "model.hpp"

/*
 * The model's facts as the description gives them, in double. Compiled without a float
 * build's -fsingle-precision-constant (runtime/core/CMakeLists.txt): 0.3 stays the double
 * 0.3, so INFO reports the description's limits exactly whatever the core's Real.
 */
namespace virhc {

namespace {
constexpr double kDefaultParams[] = VIRHC_FACT(DEFAULT_PRM);
constexpr double kReferenceDefault[] = VIRHC_FACT(REF_PARAM_DEFAULT);
constexpr double kReferenceMin[] = VIRHC_FACT(REF_PARAM_MIN);
constexpr double kReferenceMax[] = VIRHC_FACT(REF_PARAM_MAX);
constexpr double kInputMin[] = VIRHC_FACT(INPUT_MIN);
constexpr double kInputMax[] = VIRHC_FACT(INPUT_MAX);
constexpr double kInputSpeedMax[] = VIRHC_FACT(INPUT_SPEED_MAX);
constexpr double kPlausibleMin[] = VIRHC_FACT(PLAUSIBLE_MIN);
constexpr double kPlausibleMax[] = VIRHC_FACT(PLAUSIBLE_MAX);
constexpr double kMeasurementStd[] = VIRHC_FACT(MEAS_STD_DEFAULT);
constexpr double kFilterMeasStd[] = VIRHC_FACT(FILTER_MEAS_STD);
constexpr double kFilterProcStd[] = VIRHC_FACT(FILTER_PROC_STD);

template <typename Vec, std::size_t N>
Vec from_array(const double (&values)[N]) {
  static_assert(static_cast<int>(N) == Vec::RowsAtCompileTime, "model fact of the wrong size");
  return Eigen::Map<const Eigen::Matrix<double, static_cast<int>(N), 1>>(values).template cast<Real>();
}
}  // namespace

Params ModelFacts::default_params() { return from_array<Params>(kDefaultParams); }
ReferenceParams ModelFacts::default_reference() { return from_array<ReferenceParams>(kReferenceDefault); }
ReferenceParams ModelFacts::reference_min() { return from_array<ReferenceParams>(kReferenceMin); }
ReferenceParams ModelFacts::reference_max() { return from_array<ReferenceParams>(kReferenceMax); }
Input ModelFacts::input_min() { return from_array<Input>(kInputMin); }
void ModelFacts::input_limits(double (&min)[kNu], double (&max)[kNu], double (&speed)[kNu]) {
  for (int i = 0; i < kNu; ++i) {
    min[i] = kInputMin[i];
    max[i] = kInputMax[i];
    speed[i] = kInputSpeedMax[i];
  }
}
Input ModelFacts::input_max() { return from_array<Input>(kInputMax); }
Input ModelFacts::input_speed_max() { return from_array<Input>(kInputSpeedMax); }
Config ModelFacts::plausible_min() { return from_array<Config>(kPlausibleMin); }
Config ModelFacts::plausible_max() { return from_array<Config>(kPlausibleMax); }
Config ModelFacts::measurement_std() { return from_array<Config>(kMeasurementStd); }
Config ModelFacts::filter_meas_std() { return from_array<Config>(kFilterMeasStd); }
State ModelFacts::filter_proc_std() { return from_array<State>(kFilterProcStd); }
#if VIRHC_NPC > 0
PathValues ModelFacts::path_scales() {
  static constexpr double kPathScales[] = VIRHC_FACT(PATH_CONSTRAINT_SCALES);
  return from_array<PathValues>(kPathScales);
}
#else
PathValues ModelFacts::path_scales() { return PathValues::Ones(); }
#endif

}  // namespace virhc
