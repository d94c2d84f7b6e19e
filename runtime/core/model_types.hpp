/**
 * @file model_types.hpp
 * @brief The build's model sizes and the fixed-size vectors and matrices named after them.
 *
 * Every size comes from the generated headers through virhc_model.h (CMake VIRHC_MODEL).
 */
#pragma once

#include <Eigen/Core>

#include "virhc_model.h"

static_assert(VIRHC_GENERATOR_VERSION == 4, "runtime written for generator version 4: regenerate or update");

#ifndef VIRHC_OUTPUT_COST
#define VIRHC_OUTPUT_COST 1
#endif
#ifndef VIRHC_ACTUATOR_MODEL
#define VIRHC_ACTUATOR_MODEL 1
#endif
// The core's floating-point type (CMake VIRHC_REAL): double, or float for a microcontroller
// whose FPU is single precision. The generated C computes in the same type (casadi_real).
#ifndef VIRHC_REAL
#define VIRHC_REAL double
#endif

// The most VI steps per control interval a build allows (CMake VIRHC_MAX_SUBSTEPS): every
// stored step solution holds this many, so it is part of the RAM per step of horizon.
#ifndef VIRHC_MAX_SUBSTEPS
#define VIRHC_MAX_SUBSTEPS 8
#endif

namespace virhc {

using Real = VIRHC_REAL;

/** @brief The most substeps (VI steps per control interval) CONFIGURE substeps accepts. */
constexpr int kMaxSubsteps = VIRHC_MAX_SUBSTEPS;
static_assert(kMaxSubsteps >= 1, "VIRHC_MAX_SUBSTEPS must be at least 1");

/**
 * Servo lag and measurement latency in the prediction (servo_lag.hpp, ekf.hpp): a small
 * board's build may leave them out (CMake VIRHC_ACTUATOR_MODEL=OFF); CONFIGURE then refuses
 * a servo_tau or latency_s other than 0.
 */
constexpr bool kActuatorModelBuilt = VIRHC_ACTUATOR_MODEL != 0;

/**
 * The output cost (output_cost.hpp): a small board's build may leave it out (CMake
 * VIRHC_OUTPUT_COST=OFF, about 4 KB of text); CONFIGURE then refuses y_weight and
 * y_weight_terminal other than 0.
 */
constexpr bool kOutputCostBuilt = VIRHC_OUTPUT_COST != 0;

constexpr int kNx = VIRHC_NX;
constexpr int kNu = VIRHC_NU;
constexpr int kNq = VIRHC_NQ;
constexpr int kNd = VIRHC_ND;
constexpr int kNw = VIRHC_NW;
constexpr int kNy = VIRHC_NY;
constexpr int kNr = VIRHC_NR;
constexpr int kNref = VIRHC_NREF;
constexpr int kNprm = VIRHC_NPRM;
/** Inputs u = [kinematic configurations at the next step (kNk), force inputs (kNf)]. */
constexpr int kNk = VIRHC_NK;
constexpr int kNf = kNu - kNk;
static_assert(kNq == kNd + kNk && kNf >= 0, "the kinematic configurations are the tail of q and the first inputs");

/** Path constraints c(q, u, prm) <= 0 of the model (0: none; the path code compiles away). */
constexpr int kNpc = VIRHC_NPC;
static_assert(kNpc >= 0, "path constraint count");
/** At least one entry: Eigen's fixed sizes need no zero-size special case where kNpc is 0. */
constexpr int kNpcStorage = kNpc > 0 ? kNpc : 1;

/** Entries of the cost output y(x, u, prm) the output cost weighs (virhc/codegen/cost_output.py). */
constexpr int kNyc = VIRHC_NYC;
static_assert(kNyc >= 1, "every model has a cost output (default: the tracked output)");

using State = Eigen::Matrix<Real, kNx, 1>;
using Input = Eigen::Matrix<Real, kNu, 1>;
using Config = Eigen::Matrix<Real, kNq, 1>;
using Output = Eigen::Matrix<Real, kNy, 1>;
/** One VI step's unknowns [q2_dyn, multipliers]. */
using SubstepSolution = Eigen::Matrix<Real, kNw, 1>;
/** The unknowns of one control interval: column j is substep j's (only the first K are used). */
using StepSolution = Eigen::Matrix<Real, kNw, kMaxSubsteps>;
using MatA = Eigen::Matrix<Real, kNx, kNx>;
using MatB = Eigen::Matrix<Real, kNx, kNu>;
using MatUU = Eigen::Matrix<Real, kNu, kNu>;
using Gain = Eigen::Matrix<Real, kNu, kNx>;
using Params = Eigen::Matrix<Real, kNprm, 1>;
/** The model's physical parameters: Params without dt (what CONFIGURE params carries). */
using ModelParams = Eigen::Matrix<Real, kNprm - 1, 1>;
/** Path constraint values, and their Jacobians by the state and the input. */
using PathValues = Eigen::Matrix<Real, kNpcStorage, 1>;
using PathJx = Eigen::Matrix<Real, kNpcStorage, kNx>;
using PathJu = Eigen::Matrix<Real, kNpcStorage, kNu>;
/** The cost output's values, and its Jacobians by the state and the input. */
using CostOutput = Eigen::Matrix<Real, kNyc, 1>;
using CostJx = Eigen::Matrix<Real, kNyc, kNx>;
using CostJu = Eigen::Matrix<Real, kNyc, kNu>;
/** Parameters of the model's built-in reference (what CONFIGURE reference carries). */
using ReferenceParams = Eigen::Matrix<Real, kNr, 1>;
/** Unknowns of the reference map: [q, output multipliers, constraint multipliers]. */
using ReferenceSolution = Eigen::Matrix<Real, kNref, 1>;

}  // namespace virhc
