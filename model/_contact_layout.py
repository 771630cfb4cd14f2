"""Array layouts of the compiled soft-docking phase (:mod:`model._contact_kernel`).

The per-case parameter vector (``P_*``), the scalar outputs (``O_*``), the
history channels (``H_*``), the outcome codes, and the per-case work arrays of
the inner functions: the rows ``R_*`` of W (NR, NS) and the blocks ``S_*`` of
the vector S (NSW,), shared by :mod:`model._contact_law`,
:mod:`model._free_flight`, the integrator (:mod:`model._tsit5`),
:mod:`model._contact_events` and :mod:`model._contact_peaks`. Plain integers and
floats: numba reads them as compile-time constants.
"""

from __future__ import annotations

# parameter vector layout (one row per case)
P_RM, P_ZM, P_RR, P_ZB, P_ZE, P_RT, P_LS, P_TIPZ = 0, 1, 2, 3, 4, 5, 6, 7
P_CX, P_CZ, P_MC, P_IC, P_MD, P_ID = 8, 9, 10, 11, 12, 13
P_KX, P_KZ, P_KT, P_DX, P_DZ, P_DT = 14, 15, 16, 17, 18, 19
P_KC, P_NC, P_E, P_MU, P_VEPS, P_THRUST = 20, 21, 22, 23, 24, 25
P_ZLATCH, P_RLATCH, P_ZBACK, P_VINMIN, P_TMAX = 26, 27, 28, 29, 30
P_UX, P_UZ, P_L0, P_LR, P_IW2 = 31, 32, 33, 34, 35  # derived: cone-wall unit vector, lengths
P_STOP2 = 36  # > 0: end the case at the onset of the second contact episode
NP = 37
CUT = 1e-3  # gaps above this are reported as CUT (no contact is near)

NF = 3  # contact features: right wall, left wall (probe capsule), bottom (tip)
NS = 12  # state size
# history channels
H_STATE = 0  # 0..11 the state
H_FX, H_FZ, H_TY, H_FN, H_ENERGY, H_TIPX, H_TIPZ = 12, 13, 14, 15, 16, 17, 18
NH = 19

# outcome codes
TIMEOUT, CAPTURED, BACKED_OUT, MISSED, STOPPED = 0, 1, 2, 3, 4

# per-case scalar outputs
O_OUTCOME, O_TFIRST, O_TEND, O_NCONT, O_PEAKFN, O_PEN = 0, 1, 2, 3, 4, 5
O_PFX, O_PFZ, O_PTY, O_FFX, O_FFZ, O_FTY, O_VI, O_NSIM, O_NSTEP, O_NREJ = (
    6,
    7,
    8,
    9,
    10,
    11,
    12,
    13,
    14,
    15,
)
O_VZMIN = 16
O_NLOC = 17
NO = 18

# Per-case work arrays. Every state-sized vector of a case is a row of one
# (NR, NS) array and every feature-sized one a slice of one vector S, so
# that the inner functions take three arrays instead of eight to eighteen.
# The functions below _run_case (which allocates them), from the case loop
# _drive_case down, are compiled without NRT (``_nrt=False``): an array argument
# would otherwise cost an atomic reference-count increment and decrement per call
# (a quarter of the CPU time), and so would every array alias of a helper inlined
# into a reference-counted function; their callers hold the references.
R_Y, R_F0, R_YNEW, R_FNEW, R_K2, R_K3, R_K4, R_K5, R_K6 = 0, 1, 2, 3, 4, 5, 6, 7, 8
R_YT, R_YLO, R_YI, R_DYI = 9, 10, 11, 12
NR = 13
S_ACT = 0  # NF flags: 1.0 while the contact law of the feature is on
S_HC = NF  # NF Hunt-Crossley factors 1.5 (1 - e) / v_in, v_in the penetration rate at onset
S_FN, S_GAP, S_PD = 0, NF, 2 * NF + 1  # an rhs output block: fn, gap (+ latch), pdot
S_MAIN = 2 * NF  # output block of the integration
S_HIST = S_MAIN + 3 * NF + 1  # output block of the history samples
S_INV = S_HIST + 3 * NF + 1  # 1 / m_c, 1 / I_c, 1 / m_d, 1 / I_d, 1 / v_eps
S_REF = S_INV + 5  # reference angle of _sincos_near, its cos and sin
S_BEG = S_REF + 3  # the S_MAIN block at the start of the current step (for the peaks)
NSW = S_BEG + 3 * NF + 1
# (row and block indices are passed as np.int64(...): a bare global constant would be
# typed as a literal and compile one copy of the callee per value)
