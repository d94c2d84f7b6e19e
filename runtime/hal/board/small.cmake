# Initial cache (cmake -C) of the small board build: the receding horizon controller on a
# microcontroller with 64 KiB of RAM. tools/build-board.sh takes it as BOARD_CACHE:
#   BOARD_BUILD=build-board-small BOARD_CACHE=runtime/hal/board/small.cmake tools/build-board.sh crane_fw
# docs/board.md ("Small builds") has the footprint this gives and how it was measured.

# ik, lqr and rhc; the full-horizon controllers need their whole plan in RAM.
set(VIRHC_CONTROLLERS rhc CACHE STRING "")
# Windows of up to 40 steps (4 s at 10 Hz, 1.3 s at 30 Hz) where they fit a 64 KiB part; a
# model with more states gets the steps that fit (runtime/core/capacity.hpp), less the stack and
# 16 KiB for the rest (the crane's takes 12.1 KB: the reference ring, estimator, link buffers).
set(VIRHC_HORIZON_TARGET 40 CACHE STRING "")
set(VIRHC_RAM_BUDGET 65536 CACHE STRING "")
set(VIRHC_RAM_RESERVE 16384 CACHE STRING "")
# A 40-step window streamed with points up to three times as dense as the ticks
# (the host sends (horizon + 3) periods ahead).
set(VIRHC_MAX_REFERENCE_POINTS 128 CACHE STRING "")
# One VI step per interval: the chained substeps' code (6 KB of text) is more than this build
# has to spare under 64 KiB; a model that needs substeps runs on the default build.
set(VIRHC_MAX_SUBSTEPS 1 CACHE STRING "")
# A, B recomputed in every pass: 640 B less per stage for the crane, same results.
set(VIRHC_STORE_LINEARIZATION OFF CACHE BOOL "")
# libgcc's software double adder only for three uint64 -> double conversions: 840 B of text.
set(VIRHC_BOARD_FPU_UL2D ON CACHE BOOL "")
# The serial link (protocol codec, firmware loop) compiled for size: 4.7 KB of text.
set(VIRHC_LINK_FOR_SIZE ON CACHE BOOL "")
# Stack reserve. Painted high-water marks measured on this build (nominal runs, 10 s):
# rhc N = 15 and N = 40 at 10 and 30 Hz 6,456 B each, ik 4,672 B, lqr 7,064 B. Reserve: that
# maximum plus 50 %, rounded up to whole KiB (11 KiB), for the paths a nominal run does not
# take (fault handler, ESTOP inside a solve, catch-up after lost ticks, a compiler that inlines
# differently); RAM then still has 7 KiB to spare under 64 KiB.
# tests/test_board_footprint.py fails a run that leaves less than 1 KiB of it painted.
set(VIRHC_BOARD_STACK_SIZE 11264 CACHE STRING "")
# The Riccati steps' outer loops kept as loops, not straight-line code: 8.8 KB less text for
# the crane (65,328 B against 74,096 B), the same results, more instructions per step (rhc
# N = 15 at 10 Hz: 640,000 against 404,500).
set(VIRHC_RICCATI_UNROLL OFF CACHE BOOL "")
# The generated superellipse's pow as exp(y log x) (runtime/math/own_pow.c): newlib's pow and
# its tables are 7.6 KB of text.
set(VIRHC_OWN_POW ON CACHE BOOL "")
# No servo lag or measurement latency in the prediction (CONFIGURE servo_tau and latency_s
# must be 0): 6 KB of text, more than this build has to spare under 64 KiB.
set(VIRHC_ACTUATOR_MODEL OFF CACHE BOOL "")
# No output cost (CONFIGURE y_weight and y_weight_terminal must be 0): about 4 KB of text, which
# this build's 64 KiB cannot spare.
set(VIRHC_OUTPUT_COST OFF CACHE BOOL "")
