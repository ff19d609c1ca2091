"""The kernel's layouts: its output columns, the per-design table's and ZOH rows' columns,
the searched functions, the certified search's records and bounds rows; constants only.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/performance.md).
"""

from __future__ import annotations

import math

from .. import certify

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["BANDWIDTH", "BRACKET", "BUDGET", "B_DEN", "B_L", "B_NGC", "B_NGO", "B_OPL", "B_SAT",
           "DEGREES", "GAIN_GO", "GAIN_L", "HALF_PI", "IMAG_GO", "IMAG_L", "MAX_DEPTH", "MODULUS",
           "NONE", "N_B", "N_EXTREMA", "N_M", "N_OUT", "N_P", "N_R", "N_Y", "N_Z", "OUTPUTS",
           "O_CERTIFIED", "O_CIRCLE", "PEAK", "P_ANTI", "P_BX", "P_FEED", "P_GAP", "P_GKI", "P_KF",
           "P_KP", "P_KV", "P_NPOLES", "P_OMP", "P_POS", "P_RADIUS", "P_RES", "P_RHO", "P_SIGMA",
           "P_T", "P_VEL", "R_GC", "R_GO", "R_L", "R_SAT", "SIN", "SLACK", "SPLIT", "UNRESOLVED",
           "Y_GAIN_GO", "Y_GAIN_L", "Y_MODULUS", "Y_PEAK", "Z_AD", "Z_BD", "Z_POLE"]


#: the kernel's output columns, in order
OUTPUTS = (
    "loop_phase_margin_deg", "loop_gain_crossover_rad_s", "loop_gain_margin_db",
    "loop_phase_crossover_rad_s", "loop_reduction_margin_db", "loop_main_crossover_rad_s",
    "phase_margin_deg", "gain_crossover_rad_s", "gain_margin_db", "phase_crossover_rad_s",
    "_go_reduction", "_go_main_crossover",
    "modulus_margin", "peak_command_gain_v_per_m", "bandwidth_rad_s", "bandwidth_w_rad_s",
    "contour_error_ratio", "radius_error_m", "max_command_v", "certified", "pole_radius",
    "stable",
)
N_OUT = len(OUTPUTS)
O_CIRCLE = OUTPUTS.index("contour_error_ratio")  # the circle's three outputs start here
O_CERTIFIED = OUTPUTS.index("certified")
N_EXTREMA = 3
#: the certified search's bisections per grid interval (shared by the functions searched in
#: it), at most: past them an interval is taken as its ends show it, and the design is not
#: certified (as certify.MAX_LIVE caps a numpy batch)
BUDGET = 4096
DEGREES = 180.0 / math.pi

# the searched functions of the responses (L, Gc, Gsat, Go)
GAIN_L, IMAG_L, GAIN_GO, IMAG_GO, BANDWIDTH, MODULUS, PEAK = range(7)

# columns of the per-design table: complex values as (real, imaginary) pairs. A design's row
# travels as a tuple of floats (params), passed by value: no reference counting per call.
# 1 - lambda_k, rho_k, sigma_k (4 slots each: the two-mass plant's 3 poles, and a current
# loop's), b_x
P_GAP, P_RHO, P_SIGMA, P_BX = 0, 8, 16, 24
P_T, P_KP, P_KV, P_GKI, P_OMP, P_KF, P_POS, P_VEL, P_RADIUS, P_FEED = range(26, 36)
P_RES, P_ANTI = 36, 38  # the plant's resonance pole and the anti-resonance zero (z-plane)
P_NPOLES = 40  # the plant's modal poles: 3, or 4 with a current loop
N_P = 41
# rows of the grid's responses past Re, Im of L, G_c, G_sat, G_o (rows 0-7): the searched
# functions |L|^2 - 1, |G_o|^2 - 1, |1 + L|^2 and -|G_sat|^2
Y_GAIN_L, Y_GAIN_GO, Y_MODULUS, Y_PEAK = 8, 9, 10, 11
N_Y = 12
# columns of the per-design ZOH rows the loop matrices are built from: A_d (4 x 4, row by row),
# B_d, and the integrator's pole p (Eq. 8a)
Z_AD, Z_BD, Z_POLE = 0, 16, 20
N_Z = 21

#: the Taylor coefficients of sin x in powers of x^2 after the first: -1/3!, 1/5!, ... 1/25!
SIN = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(1, 13))
#: pi / 2 as the sum of two doubles
HALF_PI = (1.5707963267948966, 6.123233995736766e-17)


# ---- the certified search, compiled (analysis/certify.py and bounds.py, one design at a time)
#
# A record holds, at one frequency, z - 1 and every factor and response the bounds need: the
# columns of an (N_R, .) array, a complex number in each pair of rows (real, imaginary): pair
# k in rows 2 k, 2 k + 1, its modulus in row k of an (N_M, .) array. Columns, so that the
# loops over the grid vectorise. G_o = N_o / D_o and G_c = N_c / (1 + L) with N_o = G_vc (K_p
# + F) P_p, D_o its denominator and N_c = G_vc (K_p + F) P_t: a crossing of |G_o| or |G_c| is
# certified as one of |N_o|^2 - |D_o|^2 or |N_c|^2 - |1 + L|^2 / 2, whose bounds need no
# quotient (a quotient's bound is loose where its denominator is small, near a resonance).
(_X, _PT, _PPOS, _PVEL, _L, _FWD, _SAT, _GC, _GO, _DEN, _NGO, _NGC, _OPL) = range(13)
R_L, R_SAT, R_GC, R_GO = 2 * _L, 2 * _SAT, 2 * _GC, 2 * _GO
N_M = 13
N_R = 2 * N_M
# the bounds of an interval (rows): sup |F|, sup |F'|, sup |F''| of L, G_sat, N_o, D_o, N_c and
# 1 + L
B_L, B_SAT, B_NGO, B_DEN, B_NGC, B_OPL = range(0, 18, 3)
N_B = 18
#: bisection depth: 2^-64 of a grid interval is far below the tolerance (certify.MAX_ROUNDS)
MAX_DEPTH = 64
# what becomes of an interval: UNRESOLVED is one that could not be certified (too small to
# split, without a finite bound, or past the budget), taken as its ends show it
NONE, BRACKET, SPLIT, UNRESOLVED = 0, 1, 2, 3
SLACK = certify.SLACK
