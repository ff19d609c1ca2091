"""The kernel's layouts: its output columns, the per-design table's and ZOH rows' columns,
the searched functions, the certified search's records and bounds rows; constants only.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/performance.md).
"""

from __future__ import annotations

import math

from .. import certify

__all__ = ["BUDGET", "OUTPUTS", "_BANDWIDTH", "_BRACKET", "_B_DEN", "_B_L", "_B_NGC", "_B_NGO",
           "_B_OPL", "_B_SAT", "_DEGREES", "_DEN", "_FWD", "_GAIN_GO", "_GAIN_L", "_HALF_PI",
           "_IMAG_GO", "_IMAG_L", "_L", "_MAX_DEPTH", "_MODULUS", "_NGC", "_NGO", "_NONE", "_N_B",
           "_N_EXTREMA", "_N_M", "_N_OUT", "_N_P", "_N_R", "_N_Y", "_N_Z", "_OPL", "_O_CERTIFIED",
           "_O_CIRCLE", "_PEAK", "_P_ANTI", "_P_BX", "_P_FEED", "_P_GAP", "_P_GKI", "_P_KF",
           "_P_KP", "_P_KV", "_P_OMP", "_P_POS", "_P_RADIUS", "_P_RES", "_P_RHO", "_P_SIGMA",
           "_P_T", "_P_VEL", "_R_GC", "_R_GO", "_R_L", "_R_SAT", "_SAT", "_SIN", "_SLACK",
           "_SPLIT", "_UNRESOLVED", "_X", "_Y_GAIN_GO", "_Y_GAIN_L", "_Y_MODULUS", "_Y_PEAK",
           "_Z_AD", "_Z_BD", "_Z_POLE"]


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
_N_OUT = len(OUTPUTS)
_O_CIRCLE = OUTPUTS.index("contour_error_ratio")  # the circle's three outputs start here
_O_CERTIFIED = OUTPUTS.index("certified")
_N_EXTREMA = 3
#: the certified search's bisections per grid interval (shared by the functions searched in
#: it), at most: past them an interval is taken as its ends show it, and the design is not
#: certified (as certify.MAX_LIVE caps a numpy batch)
BUDGET = 4096
_DEGREES = 180.0 / math.pi

# the searched functions of the responses (L, Gc, Gsat, Go)
_GAIN_L, _IMAG_L, _GAIN_GO, _IMAG_GO, _BANDWIDTH, _MODULUS, _PEAK = range(7)

# columns of the per-design table: complex values as (real, imaginary) pairs. A design's row
# travels as a tuple of floats (params), passed by value: no reference counting per call.
_P_GAP, _P_RHO, _P_SIGMA, _P_BX = 0, 6, 12, 18   # 1 - lambda_k, rho_k, sigma_k (3 each), b_x
_P_T, _P_KP, _P_KV, _P_GKI, _P_OMP, _P_KF, _P_POS, _P_VEL, _P_RADIUS, _P_FEED = range(20, 30)
_P_RES, _P_ANTI = 30, 32  # the plant's resonance pole and the anti-resonance zero (z-plane)
_N_P = 34
# rows of the grid's responses past Re, Im of L, G_c, G_sat, G_o (rows 0-7): the searched
# functions |L|^2 - 1, |G_o|^2 - 1, |1 + L|^2 and -|G_sat|^2
_Y_GAIN_L, _Y_GAIN_GO, _Y_MODULUS, _Y_PEAK = 8, 9, 10, 11
_N_Y = 12
# columns of the per-design ZOH rows the loop matrices are built from: A_d (4 x 4, row by row),
# B_d, and the integrator's pole p (Eq. 8a)
_Z_AD, _Z_BD, _Z_POLE = 0, 16, 20
_N_Z = 21

#: the Taylor coefficients of sin x in powers of x^2 after the first: -1/3!, 1/5!, ... 1/25!
_SIN = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(1, 13))
#: pi / 2 as the sum of two doubles
_HALF_PI = (1.5707963267948966, 6.123233995736766e-17)


# ---- the certified search, compiled (analysis/certify.py and bounds.py, one design at a time)
#
# A record holds, at one frequency, z - 1 and every factor and response the bounds need: the
# columns of an (_N_R, .) array, a complex number in each pair of rows (real, imaginary): pair
# k in rows 2 k, 2 k + 1, its modulus in row k of an (_N_M, .) array. Columns, so that the
# loops over the grid vectorise. G_o = N_o / D_o and G_c = N_c / (1 + L) with N_o = G_vc (K_p
# + F) P_p, D_o its denominator and N_c = G_vc (K_p + F) P_t: a crossing of |G_o| or |G_c| is
# certified as one of |N_o|^2 - |D_o|^2 or |N_c|^2 - |1 + L|^2 / 2, whose bounds need no
# quotient (a quotient's bound is loose where its denominator is small, near a resonance).
(_X, _PT, _PPOS, _PVEL, _L, _FWD, _SAT, _GC, _GO, _DEN, _NGO, _NGC, _OPL) = range(13)
_R_L, _R_SAT, _R_GC, _R_GO = 2 * _L, 2 * _SAT, 2 * _GC, 2 * _GO
_N_M = 13
_N_R = 2 * _N_M
# the bounds of an interval (rows): sup |F|, sup |F'|, sup |F''| of L, G_sat, N_o, D_o, N_c and
# 1 + L
_B_L, _B_SAT, _B_NGO, _B_DEN, _B_NGC, _B_OPL = range(0, 18, 3)
_N_B = 18
#: bisection depth: 2^-64 of a grid interval is far below the tolerance (certify.MAX_ROUNDS)
_MAX_DEPTH = 64
# what becomes of an interval: _UNRESOLVED is one that could not be certified (too small to
# split, without a finite bound, or past the budget), taken as its ends show it
_NONE, _BRACKET, _SPLIT, _UNRESOLVED = 0, 1, 2, 3
_SLACK = certify.SLACK
