"""The layout of the compiled closed loop's packed arrays, named once.

The kernels of :mod:`fsnn_toolbox.sim` take flat float64/int64 arrays (numba compiles
them fast and the plain-Python twin runs on the same arrays).  This module is the one
place that says which entry of which array is what: every kernel indexes them with these
constants (numba freezes module-level integers into the machine code, so a named index
costs nothing), and every Python reader (the simulator's summary, the sweep's table, the
python-control blocks, the C exporter) decodes them with the same names.

Arrays (one run; a batch stacks them with a leading run axis)
-------------------------------------------------------------
``pp``      plant: :data:`PP_NAMES` (``J`` kg m^2, ``B`` N m s/rad, ``tau_max`` N m,
            ``v_blowup`` rad/s).
``cp``      controller: :data:`CP_NAMES`.  ``kv, lam`` are ``K_v`` and ``lambda`` (the
            cascades store ``G kv`` and ``kp`` there, so ``r = e' + kp e``); ``J_hat,
            B_hat`` the partial inverse dynamics; ``kp, kd`` the spring / PID gains (the
            cascades: ``kp, kv``); with integral action three more: ``ki`` (``G ki`` for a
            cascade), ``xi_max`` (> 0: clamp), ``conditional`` (!= 0: conditional
            integration).  Controller kind codes: :data:`CK_NAMES`.
``lawp``    weight law: :data:`LAW_NAMES` (``sigma``, ``kappa`` 1/(rad/s), ``w_max``
            (<= 0: no projection), ``dead_zone`` rad/s).
``tb``      int64 time base: :data:`TB_NAMES` (steps, scheme code :data:`MODE_NAMES`,
            steps per sample, steps per log row, plant sub-steps, steps per weight-log row
            (0: none), store the log (0/1), the chunk ``[start, stop)`` of steps to run).
``tf``      float time base: :data:`TF_NAMES` (step ``h`` s, end of the first metric
            window s, start of the last metric window s).
``fx``      per-run figure parameters: :data:`FX_NAMES` (``t_eps`` s: start of the window
            of the realised torque error; ``dJ = J - J_hat``, ``dB = B - B_hat``: the
            partial inverse dynamics' model mismatch, NaN when it has none).
``x0``      initial state: :data:`X_NAMES` (``q`` rad, ``q_dot`` rad/s, ``z`` LuGre).
``status``  :data:`STATUS_NAMES` (code, :data:`STATUS_TEXT`; stop time s).
``log``     one row per log instant, columns :data:`SIGNAL_NAMES` (``LOG_*``), plus
            :data:`LOG_INTEGRAL` with integral action.
``acc``     accumulators at the log instants: :data:`ACC_NAMES` (``ACC_*``).
``cl``      the controller's output at one instant: :data:`CL_NAMES` (``CL_*``).
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "PP_J", "PP_B", "PP_TAU_MAX", "PP_V_BLOWUP", "PP_NAMES",
    "CP_KV", "CP_LAM", "CP_J_HAT", "CP_B_HAT", "CP_KP", "CP_KD", "CP_KI", "CP_XI_MAX",
    "CP_CONDITIONAL", "CP_NAMES",
    "CK_OPEN_LOOP", "CK_PD", "CK_INVERSE_DYNAMICS", "CK_PD_FSNN", "CK_REGRESSOR", "CK_EXACT",
    "CK_SPRING", "CK_CASCADE", "CK_CASCADE_FSNN", "CK_PID", "CK_NAMES",
    "LAW_SIGMA", "LAW_KAPPA", "LAW_W_MAX", "LAW_DEAD_ZONE", "LAW_NAMES",
    "TB_N_STEPS", "TB_MODE", "TB_STEPS_PER_SAMPLE", "TB_LOG_EVERY", "TB_N_SUB", "TB_WLOG_EVERY",
    "TB_STORE_LOG", "TB_START", "TB_STOP", "TB_NAMES",
    "MODE_CONTINUOUS", "MODE_RK4", "MODE_SAMPLED", "MODE_NAMES",
    "TF_H", "TF_FIRST_END", "TF_LAST_START", "TF_NAMES",
    "FX_T_EPS", "FX_DJ", "FX_DB", "FX_NAMES",
    "X_Q", "X_V", "X_Z", "X_NAMES",
    "ST_CODE", "ST_TIME", "STATUS_NAMES", "STATUS_TEXT",
    "SIGNAL_NAMES", "N_SIGNALS", "LOG_T", "LOG_Q", "LOG_Q_DOT", "LOG_Q_D", "LOG_Q_D_DOT", "LOG_E",
    "LOG_E_DOT", "LOG_R", "LOG_TAU", "LOG_TAU_PD", "LOG_TAU_FSNN", "LOG_FRICTION",
    "LOG_DISTURBANCE", "LOG_W_NORM", "LOG_Z", "LOG_INTEGRAL",
    "ACC_NAMES", "N_ACC", "ACC_SSE", "ACC_N", "ACC_SSE_FIRST", "ACC_N_FIRST", "ACC_SSE_LAST",
    "ACC_N_LAST", "ACC_SSE_FRICTION_LAST", "ACC_MAX_E", "ACC_SS_TAU", "ACC_MAX_TAU",
    "ACC_N_STUCK", "ACC_EPS_REALISED", "ACC_MAX_E_LAST", "ACC_SUP_R_LAST", "ACC_V_MAX",
    "ACC_Q_MIN_LAST", "ACC_Q_MAX_LAST", "ACC_SLIPS_LAST", "ACC_SLIP_FIRST", "ACC_SLIP_LAST",
    "CL_TAU", "CL_TAU_PD", "CL_TAU_AD", "CL_K", "CL_R", "CL_E", "CL_E_DOT", "CL_NAMES", "N_CL",
    "fields",
]

# ------------------------------------------------------------------ pp: the plant
PP_J = 0
PP_B = 1
PP_TAU_MAX = 2
PP_V_BLOWUP = 3
PP_NAMES = ("J", "B", "tau_max", "v_blowup")

# ------------------------------------------------------------------ cp: the controller
CP_KV = 0
CP_LAM = 1
CP_J_HAT = 2
CP_B_HAT = 3
CP_KP = 4
CP_KD = 5
CP_KI = 6
CP_XI_MAX = 7
CP_CONDITIONAL = 8
CP_NAMES = ("kv", "lam", "J_hat", "B_hat", "kp", "kd", "ki", "xi_max", "conditional")

#: controller kind codes (``ckind``), as :data:`fsnn_toolbox.sim.controllers.CONTROLLER_KINDS`
CK_OPEN_LOOP = 0
CK_PD = 1
CK_INVERSE_DYNAMICS = 2
CK_PD_FSNN = 3
CK_REGRESSOR = 4
CK_EXACT = 5
CK_SPRING = 6
CK_CASCADE = 7
CK_CASCADE_FSNN = 8
CK_PID = 9
CK_NAMES = ("open_loop", "pd", "inverse_dynamics", "pd_fsnn", "regressor", "exact", "spring",
            "cascade", "cascade_fsnn", "pid")

# ------------------------------------------------------------------ lawp: the weight law
LAW_SIGMA = 0
LAW_KAPPA = 1
LAW_W_MAX = 2
LAW_DEAD_ZONE = 3
LAW_NAMES = ("sigma", "kappa", "w_max", "dead_zone")

# ------------------------------------------------------------------ tb, tf: the time base
TB_N_STEPS = 0
TB_MODE = 1
TB_STEPS_PER_SAMPLE = 2
TB_LOG_EVERY = 3
TB_N_SUB = 4
TB_WLOG_EVERY = 5
TB_STORE_LOG = 6
TB_START = 7
TB_STOP = 8
TB_NAMES = ("n_steps", "mode", "steps_per_sample", "log_every", "n_sub", "wlog_every",
            "store_log", "start", "stop")

#: scheme codes (``tb[TB_MODE]``), as ``time.mode`` of a scenario
MODE_CONTINUOUS = 0
MODE_RK4 = 1
MODE_SAMPLED = 2
MODE_NAMES = ("continuous", "rk4", "sampled")

TF_H = 0
TF_FIRST_END = 1
TF_LAST_START = 2
TF_NAMES = ("h", "first_end", "last_start")

# ------------------------------------------------------------------ fx: figure parameters
FX_T_EPS = 0
FX_DJ = 1
FX_DB = 2
FX_NAMES = ("t_eps", "dJ", "dB")

# ------------------------------------------------------------------ x0, status
X_Q = 0
X_V = 1
X_Z = 2
X_NAMES = ("q", "q_dot", "z")

ST_CODE = 0
ST_TIME = 1
STATUS_NAMES = ("code", "time")
#: status code -> what stopped the run
STATUS_TEXT = {
    0: "ok",
    1: "the plant state (q, q_dot) became non-finite",
    2: "the velocity exceeded the blow-up limit",
    3: "the control torque became non-finite or exceeded the blow-up limit",
    4: "the adaptive weights became non-finite",
}

# ------------------------------------------------------------------ log columns
#: logged columns, in order
SIGNAL_NAMES = ("t", "q", "q_dot", "q_d", "q_d_dot", "e", "e_dot", "r", "tau", "tau_pd",
                "tau_fsnn", "friction", "disturbance", "w_norm", "z")
N_SIGNALS = len(SIGNAL_NAMES)
LOG_T = 0
LOG_Q = 1
LOG_Q_DOT = 2
LOG_Q_D = 3
LOG_Q_D_DOT = 4
LOG_E = 5
LOG_E_DOT = 6
LOG_R = 7
LOG_TAU = 8
LOG_TAU_PD = 9
LOG_TAU_FSNN = 10
LOG_FRICTION = 11
LOG_DISTURBANCE = 12
LOG_W_NORM = 13
LOG_Z = 14
#: the integrator state's column (present only with integral action)
LOG_INTEGRAL = N_SIGNALS

# ------------------------------------------------------------------ acc: accumulators
#: accumulators, in order.  Sums and counts over the log instants: all of the run, the
#: first window (``t <= tf[TF_FIRST_END]``) and the last window (``t >= tf[TF_LAST_START]``);
#: ``sse_friction_last`` is ``sum (tau_fsnn - friction)^2`` over the last window;
#: ``ss_tau = sum tau^2``, ``max_tau = max |tau|``, ``n_stuck`` the log instants with
#: ``q' = 0``; ``eps_realised = max |friction - tau_fsnn - d + dJ (q_d'' + lam e') + dB
#: (q_d' + lam e)|`` from ``fx[FX_T_EPS]`` on; ``max_e_last``, ``sup_r_last``: ``max |e|``,
#: ``max |r|`` over the last window; ``v_max = max |q'|``; ``q_min_last, q_max_last``; and
#: the hunting figures of the last window (filled after the run by the batch kernel):
#: ``slips_last`` slip onsets after a stick of >= 3 log instants with ``|q'| <= 0.01
#: v_max``, the times of the first and last of them.
ACC_NAMES = ("sse", "n", "sse_first", "n_first", "sse_last", "n_last", "sse_friction_last",
             "max_e", "ss_tau", "max_tau", "n_stuck", "eps_realised", "max_e_last",
             "sup_r_last", "v_max", "q_min_last", "q_max_last", "slips_last", "slip_first",
             "slip_last")
N_ACC = len(ACC_NAMES)
ACC_SSE = 0
ACC_N = 1
ACC_SSE_FIRST = 2
ACC_N_FIRST = 3
ACC_SSE_LAST = 4
ACC_N_LAST = 5
ACC_SSE_FRICTION_LAST = 6
ACC_MAX_E = 7
ACC_SS_TAU = 8
ACC_MAX_TAU = 9
ACC_N_STUCK = 10
ACC_EPS_REALISED = 11
ACC_MAX_E_LAST = 12
ACC_SUP_R_LAST = 13
ACC_V_MAX = 14
ACC_Q_MIN_LAST = 15
ACC_Q_MAX_LAST = 16
ACC_SLIPS_LAST = 17
ACC_SLIP_FIRST = 18
ACC_SLIP_LAST = 19

# ------------------------------------------------------------------ cl: controller output
CL_TAU = 0
CL_TAU_PD = 1
CL_TAU_AD = 2
CL_K = 3
CL_R = 4
CL_E = 5
CL_E_DOT = 6
CL_NAMES = ("tau", "tau_pd", "tau_ad", "k", "r", "e", "e_dot")
N_CL = len(CL_NAMES)

# ------------------------------------------------------------------ scratch: the loop's work
# The closed loop's ``scratch`` array (sim._kernels._loop_core, scratch_size): the basis work
# (its size), the features ``phi`` (nw, at least 1) and the FSNN inputs (at least 1), then
# this fixed block (offsets from its start), then five weight-sized RK4 stages and the plant
# step's output with its memo (SCR_TMP).
SCR_RS = 0          # q_d, q_d', q_d'' (3)
SCR_DS = 3          # d, d', d'' (3)
SCR_COUT = 6        # control_law's output this instant (N_CL)
SCR_X = 15          # the plant state q, q', z (3)
SCR_CL = 18         # the controller output held over the step (N_CL)
SCR_XI = 25         # the integrator state (1)
N_SCR_FIXED = 26
SCR_TMP = 5         # the plant step's output and its memo of the exponentials


def fields(array: Iterable[float], names: tuple[str, ...]) -> dict[str, float]:
    """A packed array as a dict by name (for reading and messages, not for hot loops).

    Parameters
    ----------
    array : array-like
        One packed vector (``pp``, ``cp``, ``lawp``, ``acc`` ...).
    names : tuple of str
        Its names (:data:`PP_NAMES`, :data:`CP_NAMES` ...); entries past the array's end
        are left out.

    Returns
    -------
    dict of str -> float
    """
    return {n: float(v) for n, v in zip(names, array)}
