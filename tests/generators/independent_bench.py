r"""Independent bench-data generator for the planar docking test of the compliant joint.

This module writes campaign folders in the format of ``docs/calibration.md`` ("Campaign
format") from the physics of the bench alone.  It shares no code with the project (no
import of ``model``, ``optimise``, ``uq`` or ``reports``); only numpy, scipy and pyyaml are
used.  Its purpose is to grade the calibration command against data that the project's own
forward model did not produce.

Physics
=======

Bench and coordinates
---------------------
Planar bench of Sec. 5.1 of the paper: the chaser (2U mock-up, uniform box of
``a_x x a_y x a_z = 0.10 x 0.20 x 0.10`` m, ``y`` vertical, mass ``m = 2.3`` kg) is latched
rigidly to the joint's mobile part and moves in the horizontal plane: ``x`` lateral, ``z``
along the docking axis, ``theta`` the rotation about ``+y`` (right-handed: a positive
``theta`` turns the ``+z`` axis toward ``+x``).  The generalised coordinates are

.. math::  q = (x, z, \theta)

the deflection of the joint centre CJ (the point where the joint's springs and dampers act)
relative to the fixed stator.  The chaser's CM sits at ``r = (0, 0, d)`` from CJ in the body
frame; ``d = -0.085`` m by default (errata item 7: the CM is 85 mm behind the joint centre).

Mass matrix about CJ
--------------------
For small angles the CM displacement is ``u + theta e_y x r``; with ``e_y x e_z = e_x``
this is ``(x + d theta, z)``.  The kinetic energy of the rigid body is

.. math::
    T = \tfrac12 m[(\dot x + d\dot\theta)^2 + \dot z^2] + \tfrac12 I_y^{CM}\dot\theta^2
      = \tfrac12 \dot q^T M \dot q,

.. math::
    M = \begin{pmatrix} m & 0 & m d \\ 0 & m & 0 \\ m d & 0 & I_y^{CM} + m d^2 \end{pmatrix},
    \qquad I_y^{CJ} = I_y^{CM} + m d^2 .

The off-diagonal ``M_{x\theta} = m d`` is negative for the default ``d < 0``; with ``d = 0``
the matrix is diagonal and the three DoFs decouple.  Box inertia about the CM (principal,
joint axes): ``I_x = m(a_y^2 + a_z^2)/12``, ``I_y = m(a_x^2 + a_z^2)/12``,
``I_z = m(a_x^2 + a_y^2)/12``; at 2.3 kg: (0.009583, 0.003833, 0.009583) kg m^2, so
``I_y^{CJ} = 0.02045`` kg m^2.  A per-run mass scales all inertias at fixed geometry.

Joint and equations of motion
-----------------------------
Linear springs and viscous dampers per DoF at CJ; the loads of the joint ON THE STATOR are

.. math::  L = (F_x, F_z, T_y) = K q + C \dot q,\quad K = diag(k_x, k_z, k_\theta),
           \; C = diag(c_x, c_z, c_\theta)

and the chaser obeys ``M q'' = -L + Q_b`` (``Q_b`` an external generalised load, zero unless
``bias_load`` is on).  Sign convention: ``z > 0`` pushes the chaser into the joint, so a
positive ``F_z`` is compression of the stator and both channels read positive in compression.
Default TRUE stiffnesses are the bench's measured ones for the Table 2 prototype:
``k_z = 3265`` N/m, ``k_theta = 12.88`` N m/rad (Table 3, with joint), ``k_x = 16570`` N/m
(Eq. 19).  Damping follows Eq. 8, ``c_j = eta_j sqrt(k_j m_j)`` with
``m_j = diag(M) = (m, m, I_y^CJ)`` of the TRUE mass properties and ``eta_j = 0.15`` (or the
frequency law below); the caller may give ``c`` directly.  With the defaults the undamped
coupled modes are 3.86 Hz (tilt, with some lateral motion), 6.00 Hz (axial) and 32.3 Hz
(lateral-rocking).

Load cells (Eq. 20, ``b_LC = 0.138`` m): ``F_z = F_ch0 + F_ch1``,
``T_y = b_LC/2 (F_ch0 - F_ch1)``, hence

.. math::  F_{ch0} = F_z/2 + T_y/b_{LC},\qquad F_{ch1} = F_z/2 - T_y/b_{LC}.

The cells lie in the plane of CJ, so ``F_x`` does not load them (no lever arm).

Initial state at latch (run-to-run random, around Eq. 18): ``x' = +-U(2, 7)`` mm/s,
``z' = U(8, 16)`` mm/s (closing direction is ``+z``), ``theta' = +-U(8, 25)`` deg/s,
``x0, z0 = U(-0.1, 0.1)`` mm, ``theta0 = U(-0.2, 0.2)`` deg.  The ODE is integrated with
``scipy.integrate.solve_ivp`` (DOP853, ``rtol = 1e-11`` and ``atol = rtol * scale`` per state;
LSODA with the analytic Jacobian when a sharp friction regularisation makes it stiff; Radau
on request), dense output sampled at the load rate.
``closed_form_run`` is an independent second path for the linear cases: the eigen-solution
``y(t) = y_p + V exp(Lambda t) V^-1 (y0 - y_p)`` of ``y' = A y + b``,
``A = [[0, I], [-M^-1 K, -M^-1 C]]``, ``b = [0, M^-1 Q_b]``, ``y_p = -A^-1 b``.

General form (used by the integrator, covers every effect; the state friction laws add
their states after ``[Q, Q']``, see ``friction``): coordinates
``Q = (x, z_a, theta_a[, phi_s][, z_s])`` (chaser pose relative to the laboratory, then the
support DoFs of ``support_mode``), joint deflection ``delta = S Q = (x, z_a - z_s,
theta_a - phi_s)``, and

.. math::
    M_Q \ddot Q = Q_b - S^T L(\delta, \dot\delta) - K_s Q - C_s \dot Q,

with ``M_Q = blockdiag(M, J_s, m_s)``, ``L`` the joint load on the stator (linear, or with
the hardening/friction laws below) and ``K_s``, ``C_s`` the support springs/dampers to
ground.  Without support, ``Q = q`` and this is ``M q'' = -L + Q_b``.

Record before the latch
-----------------------
``latch_time`` (default 0.5 s) of approach at the load rate: the load cells read the noise
(and offsets/drift/pickup when on) plus one CONTACT PULSE per run, a half-sine
``a_ch sin(pi (t - t0)/T)`` on both channels, ``a_ch = U(0.2, 0.5)`` N independently per
channel, ``T = U(20, 40)`` ms, ending ``U(50, 150)`` ms before the latch (timings shrink in
proportion when ``latch_time < 0.5`` s), so the first half of the pre-latch record is clean.
The camera sees the approach: ``q(t) = q0 + q'0 (t - t_latch)``.

Camera
------
10 fps (Logitech C270): frames at ``t_k = phi + k / f_cam`` (random phase ``phi`` per run),
written on the load-sample row nearest ``t_k`` but taken at ``t_k + U(-5, 5)`` ms (jitter,
unlogged; ``camera_rows="actual"`` writes it on the row nearest the jittered time instead);
Gaussian pose noise 0.2 mm on ``x, z`` and 0.1 deg on ``theta``; each frame dropped with
probability 3 %; NaN on all other rows.  The pose is that of the chaser (CJ) relative to
the laboratory, i.e. the deflection ``q`` plus any support motion.

``camera=False``: a bench without camera.  The header keeps ``x_m, z_m, theta_rad`` but
every row holds NaN there; ``campaign.yaml`` still declares the nominal ``camera_rate``
(the format requires a value in (0, 1e6] Hz; the columns simply hold no frame) and the
truth says ``camera.present = False`` with no frames per run.  The camera has its own
random stream, so the loads are byte-identical to those of the same seed with the camera.

Noise of the load-cell chain (independent per channel)
------------------------------------------------------
``e_n = rho e_{n-1} + w_n`` (AR(1), ``rho = 0.5``, ``w`` white Gaussian of std
``sigma_w``), then a causal 2nd-order Butterworth low-pass at 150 Hz (``scipy.signal.sosfilt``,
1000-sample burn-in so the noise is stationary from the first sample), then the ADC: 14 bit
over +-10 N, ``LSB = 20 / 2**14 = 1.2207e-3`` N, ``F_q = LSB round(F / LSB)`` applied to the
whole reading (signal + noise).  ``sigma_w`` is set so the std of the final noise (filtered
noise plus quantisation, ``LSB^2/12``) equals ``noise`` (default 0.004 N).  With
``noise = 0`` there is neither noise nor quantisation.  The filter acts on the noise only:
the mechanical signal is recorded unfiltered.

*White-equivalent sigma* (what ``noise_equivalent_size`` compares with): the std of the
white noise that has the same power spectral density at low frequency (the band of the
joint modes, well below the 150 Hz corner), i.e. ``sigma_we^2 = sum_k gamma(k)`` =
``fs * S_two-sided(0)`` = ``sigma_w^2 / (1 - rho)^2 + LSB^2 / 12``.  For the defaults
``sigma_we = 8.76`` mN while the marginal std is 4.0 mN.  Both are in the truth.

Effects (switchable, never declared in campaign.yaml)
=====================================================
Library-type effects:

1. ``frequency_dependent_loss``: ``eta(f) = eta_1 (f / 1 Hz)^alpha``, a power law with
   ``alpha = log10(eta_10 / eta_1)``, through ``eta_1 = eta`` (0.15) at 1 Hz and
   ``eta_10 = 0.24`` at 10 Hz (Sec. 3); each DoF uses ``eta(f_j)``, ``f_j = sqrt(k_j/m_j)/2 pi``.
   Magnitude ``eta_10`` (size: ``eta_10 - eta_1``).
2. ``cm_offset_coupling``: the truth uses ``d_true`` (default -0.085 m) in ``M`` while the
   campaign declares ``cm_offset = [0, 0, d_declared]`` (default 0).  Size: ``|d_true|``
   with ``d_declared = 0``.
3. ``bias_load``: constant force ``force`` (default 0.076 N, the fans of Sec. 5.1) on the
   chaser's CM along ``+z`` after the latch, optional torque ``torque`` (N m) about ``y``:
   ``Q_b = (0, force, torque)`` (a ``z`` force through the CM has no moment about CJ since
   ``r`` is along ``z``).  The steady deflection gives a constant load on both channels.
4. ``hardening``: ``F_z = k_z q0z sinh(z / q0z)``, ``T_y = k_theta q0t sinh(theta / q0t)``
   (spring part; damping unchanged).  ``q0z = z_ref / sqrt(h_z)``,
   ``q0t = theta_ref / sqrt(h_theta)``, ``z_ref = 1`` mm, ``theta_ref = 1`` deg, magnitude
   ``h`` (default 1; secant stiffness ``sinh(u)/u = 1 + u^2/6 + ...``).  Per DoF:
   ``h_z``, ``h_theta`` (default ``h``); ``h_* = 0`` gives ``q0 = inf``, exactly linear on
   that DoF (the other may harden).  ``q0_z``/``q0_theta`` may be given instead (the truth
   then holds ``h_* = (ref / q0)^2``).  Potential ``k q0^2 (cosh(u / q0) - 1)``.
5. ``friction``: dry friction in parallel with the joint on ``z`` (level ``F_c``, N) and
   ``theta`` (level ``T_c``, N m), law chosen by ``law``.  Defaults ``F_c = 0.02`` N,
   ``T_c = 0.002`` N m (size: ``F_c``, with ``T_c = 0.1 m * F_c``).  Either level may be 0:
   that DoF then has no friction term and no friction state at all (exactly linear), so
   friction can act on one DoF only.  Below, per DoF, ``v`` is the deflection rate
   (``z'`` or ``theta'``) and ``F`` the friction load ON THE STATOR, added to ``L`` (the
   chaser feels ``-F``; it loads the cells); on ``theta`` read ``T_c, T_s, w_s`` for
   ``F_c, F_s, v_s``.  Parameters not used by a law are refused.

   * ``law = "stribeck"`` (default; memoryless, regularised):
     ``F(v) = [F_c + (F_s - F_c) exp(-(|v|/v_s)^delta)] tanh(v / v_r)``, ``F_s =
     static_ratio F_c`` (1.5), ``v_s = 2`` mm/s, ``w_s = 0.02`` rad/s, ``delta = 2``,
     ``v_r = reg v_s`` (``reg = 0.025``; smooth at 0).
   * ``law = "lugre"`` (Canudas de Wit, Olsson, Astrom, Lischinsky 1995, IEEE TAC 40(3)):
     the contact as elastic bristles of mean deflection ``z_b`` (one extra ODE state per
     DoF, ``z_b = 0`` at the latch: relaxed bristles),

     .. math::
        \dot z_b = v - \sigma_0 \frac{|v|}{g(v)} z_b,\quad
        g(v) = F_c + (F_s - F_c) e^{-(|v|/v_s)^\delta},\quad
        F = \sigma_0 z_b + \sigma_1 \dot z_b + \sigma_2 v .

     At constant ``v`` the bristles relax (rate ``sigma0 |v| / g``) to
     ``z_b = g(v) sgn(v) / sigma0``, so the steady force is the Stribeck curve
     ``g(v) sgn(v) + sigma2 v`` without any regularisation; near ``v = 0`` the contact
     sticks on the bristle spring ``sigma0`` (presliding: at most ``F_s / sigma0``
     without sliding).  ``F_s, v_s, w_s, delta`` as for Stribeck.  Stiffness
     ``sigma0_z = F_c / bristle_z``, ``sigma0_theta = T_c / bristle_theta`` with rest
     deflections ``bristle_z = 1e-5`` m and ``bristle_theta = 1e-4`` rad (2000 N/m and
     20 N m/rad at the default levels), small against the ringing (0.2-0.4 mm, 6-18 mrad);
     or given directly.  Bristle damping ``sigma1_j = 2 zeta_bristle sqrt(sigma0_j m_j)``
     (``zeta_bristle = 0.01``, ``m_j`` the TRUE ``(m, I_y^CJ)`` of the run: 1.36 N s/m and
     0.0128 N m s/rad at 2.3 kg, 10 % and 17 % of ``c_z``, ``c_theta``) unless
     ``sigma1_z``/``sigma1_theta`` are given.  ``sigma2_z = sigma2_theta = 0`` (the joint's
     viscous ``c_j`` is already in ``L``).  Passivity: with the stored energy
     ``V_b = sigma0 z_b^2 / 2`` and ``v = z_b' + sigma0 |v| z_b / g``,
     ``F v - V_b' = sigma2 v^2 + sigma0^2 |v| z_b^2 / g + sigma1 sigma0 |v| z_b z_b' / g
     + sigma1 z_b'^2``, a quadratic form in ``(z_b, z_b')`` that is >= 0 iff
     ``sigma1 |v| <= 4 g(v)``: guaranteed for ``|v| < 4 min(F_c, F_s) / sigma1`` (59 mm/s and
     0.63 rad/s at the defaults, above the latch speeds 16 mm/s and 0.44 rad/s; truth
     ``passive_below_speed``).
   * ``law = "dahl"`` (Dahl 1968): the force itself is the state (0 at the latch),

     .. math::  \dot F = \sigma_0 v \left(1 - \frac{F}{F_c} \mathrm{sgn}(v)\right)
                        = \sigma_0 \left(v - \frac{|v|}{F_c} F\right).

     Rate independent (``dF/dx = sigma0 (1 - F sgn(v) / F_c)`` along the sliding path),
     ``F -> F_c sgn(v)`` over the deflection ``F_c / sigma0`` (at constant ``v``:
     ``F = F_c sgn(v) (1 - exp(-sigma0 |v| t / F_c))`` from 0); no Stribeck peak, no
     viscous part; ``sigma0`` as for LuGre (``bristle_*`` or ``sigma0_*``).  Passive:
     with ``V = F^2 / (2 sigma0)``, ``F v - V' = |v| F^2 / F_c >= 0``.  Steady hysteresis
     loop under an imposed ``x = A sin(w t)``: area ``4 F_c (A - l tanh(A / l))``,
     ``l = F_c / sigma0``.

   The state laws' states are appended to the ODE state (``[Q, Q', z_f]``, one per active
   DoF, absolute tolerance ``rtol`` times ``F_c / sigma0`` (LuGre) or ``F_c`` (Dahl)).  The
   right-hand side is continuous (``|v|`` has a kink at each reversal); DOP853 by default
   (relaxation rates ``sigma0 v / g`` up to ~4e3 1/s at the defaults: not stiff; the
   results agree with LSODA and Radau to ~5e-10 relative at ``rtol = 1e-11``), LSODA with
   the analytic Jacobian when ``sigma0 v_ref / g_min > 2e4`` 1/s.  ``mechanical_energy``
   includes the element's stored energy, so with no bias load it cannot increase.
   Truth: ``effects["friction"]`` (resolved inputs incl. ``law`` and ``sigma0_*``;
   ``sigma1_* = None`` means "from ``zeta_bristle`` per run") and per run ``friction``:
   ``law``, ``dofs``, ``F_c``, ``T_c`` and, by law, ``F_s, T_s, v_s, w_s, delta``
   (Stribeck, LuGre), ``v_r, w_r`` (Stribeck), ``sigma0`` and ``rest_deflection`` (LuGre,
   Dahl: ``[z, theta]``), ``sigma1``, ``sigma2``, ``passive_below_speed`` (LuGre),
   ``state_rate_max_per_s``.
6. ``channel_gain_mismatch``: channel 0 reads ``(1 + g)`` times its true load (contact pulse
   included); default ``g = 0.03``.

Out-of-library effects:

7. ``support_mode``: the stator and load-cell support as a rigid body of inertia
   ``J_s = mass_ratio * I_y^CJ`` (default ratio 2) on the torsional stiffness
   ``k_s = J_s (2 pi f_s)^2`` of the cells, damping ``c_s = 2 zeta sqrt(k_s J_s)`` (zeta 0.03).
   ``f_s`` is the support's own frequency (chaser removed): ``frequency`` in Hz or
   ``ratio_to_tilt * f_tilt`` (default 1.15 times the coupled tilt mode of the run).  The
   joint deflection is ``theta_a - phi_s``; ``J_s phi_s'' = T_joint - k_s phi_s - c_s phi_s'``
   and the cells read ``T_y = k_s phi_s``.  ``direction`` ``"z"`` or ``"both"`` adds the
   axial analogue (mass ``mass_ratio * m``, ``frequency_z`` or ``ratio_to_axial * f_axial``),
   the cells then read ``F_z = k_sz z_s``.
8. ``mains_pickup``: ``A sin(2 pi 50 t + phi)`` on channel 0 and
   ``0.8 A sin(2 pi 50 t + phi + 0.3)`` on channel 1, ``phi`` random per run; ``A = 0.01`` N.
9. ``thermal_drift``: offset drift ``A (1 - exp(-t / tau))`` on channel 0 and ``-0.7`` times
   it on channel 1 over the whole record, ``A = 5`` mN, ``tau = 2`` s.

Use
===
``generate(folder, effects, ...)`` writes a campaign and returns the truth;
``CASES[name](folder, seed=...)`` are named scenarios; ``noise_equivalent_size(effect)`` is
the size at which an effect's noise-free contribution to the post-latch record has an RMS
equal to ``sigma_we``; ``sized_effect(effect, size)`` turns a size into effect parameters.
``campaign_shapes()`` describes, without simulating, the shape of every case (runs,
designs, masses, camera, ADC, noise, effects) for a benchmark to iterate over;
``friction_element_response`` drives one DoF's friction law alone with an imposed velocity
and ``friction_states`` evaluates the friction force/state along a simulated run.

Scenarios beyond one-effect-at-default: ``three_run_single_design`` (3 runs),
``two_masses`` (4 runs, 2.3/3.4/2.3/3.4 kg), ``no_camera``, ``no_camera_friction``,
``adc_12bit_noisy`` (12 bit, 8 mN), ``cm_declared_off_22mm`` (``d_true = -0.085``,
``d_declared = -0.063`` m), ``friction_z_only``, ``friction_theta_only``,
``friction_both`` (Stribeck, the off level 0), ``friction_lugre``, ``friction_dahl``,
``bias_torque_only`` (3e-3 N m, no force), ``hardening_z_only``, ``hardening_theta_only``
(``h = 1`` on one DoF, 0 on the other), ``two_effects_bias_friction``,
``two_effects_gain_hardening``.

Notes for users
---------------
* Sizes: ``sized_effect(effect, 0)`` is the reference of ``noise_equivalent_size``.  For
  ``cm_offset_coupling`` that reference is a campaign with ``d_true = d_declared = 0`` (not
  the default -0.085 m campaign); for ``frequency_dependent_loss`` it is constant
  ``eta_1 = eta``.  ``support_mode`` has no scalar size (its frequency is its parameter).
* The default ``cm_offset_coupling`` changes only the DECLARATION (the default truth already
  has ``d = -0.085`` m); the records equal those of the clean campaign of the same seed.
* Random draws come from independent streams per (seed, run, purpose): switching an effect
  on or off never changes the initial states, the noise, the camera or the pulses.
* The truth holds the coupled modes of each run (``modes``), the support-dominated coupled
  mode (``support``), the friction law and constants (``friction``), the noise models
  (``noise``), the camera presence and rows/times.
* Damping from Eq. 8 uses the TRUE mass properties; when ``d_true`` differs from the
  declaration, the true ``c_theta`` differs from the one a model built on the declaration
  would compute.  Give ``c_true`` to pin it.
* ``duration`` is the post-latch length: a record is ``latch_time + duration`` long,
  ``round((latch_time + duration) * load_rate) + 1`` samples.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import yaml
from scipy import integrate, linalg, signal

__all__ = [
    "B_LC",
    "PROTOTYPE_DESIGN",
    "NOMINAL_DESIGN",
    "K_PROTOTYPE",
    "K_NOMINAL",
    "EFFECT_DEFAULTS",
    "LIBRARY_EFFECTS",
    "OUT_OF_LIBRARY_EFFECTS",
    "CASES",
    "FRICTION_LAWS",
    "FRICTION_LAW_DEFAULTS",
    "campaign_shapes",
    "generate",
    "clean_campaign",
    "sized_effect",
    "noise_equivalent_size",
    "effect_contribution_rms",
    "noise_model",
    "noise_psd",
    "box_inertia",
    "mass_matrix",
    "build_run_physics",
    "simulate_run",
    "closed_form_run",
    "mechanical_energy",
    "friction_states",
    "friction_element_response",
]

B_LC = 0.138  # m, load-cell spacing (Eq. 20)
BOX = (0.10, 0.20, 0.10)  # m, chaser box along x, y, z
MASS0 = 2.3  # kg
D0 = -0.085  # m, CM offset along z from CJ (errata 7)
PROTOTYPE_DESIGN = {"d_e": 80.0, "d_i": 40.0, "b": 20.5, "t": 1.5, "H": 73.0, "eps_r": 0.25}
NOMINAL_DESIGN = {"d_e": 80.0, "d_i": 40.0, "b": 16.5, "t": 1.5, "H": 73.0, "eps_r": 0.0}
K_PROTOTYPE = (16570.0, 3265.0, 12.88)  # k_x (Eq. 19), k_z, k_theta (Table 3, with joint)
K_NOMINAL = (14471.0, 1573.0, 9.361)  # Eq. 12 (FEM), used for the nominal design
CAMERA_NOISE = (2e-4, 2e-4, math.radians(0.1))  # pose noise std: x (m), z (m), theta (rad)

LIBRARY_EFFECTS = (
    "frequency_dependent_loss",
    "cm_offset_coupling",
    "bias_load",
    "hardening",
    "friction",
    "channel_gain_mismatch",
)
OUT_OF_LIBRARY_EFFECTS = ("support_mode", "mains_pickup", "thermal_drift")

EFFECT_DEFAULTS: dict[str, dict] = {
    "frequency_dependent_loss": {"eta_1": None, "eta_10": 0.24},
    "cm_offset_coupling": {"d_true": -0.085, "d_declared": 0.0},
    "bias_load": {"force": 0.076, "torque": 0.0},
    "hardening": {
        "h": 1.0,
        "z_ref": 1e-3,
        "theta_ref": math.radians(1.0),
        "h_z": None,
        "h_theta": None,
    },
    "friction": {
        "F_c": 0.02,
        "T_c": 0.002,
        "static_ratio": 1.5,
        "v_s": 2e-3,
        "w_s": 0.02,
        "delta": 2.0,
        "reg": 0.025,
        "law": "stribeck",
    },
    "channel_gain_mismatch": {"g": 0.03},
    "support_mode": {
        "frequency": None,
        "ratio_to_tilt": 1.15,
        "zeta": 0.03,
        "mass_ratio": 2.0,
        "direction": "theta",
        "frequency_z": None,
        "ratio_to_axial": 1.15,
    },
    "mains_pickup": {"amplitude": 0.01, "frequency": 50.0, "channel_ratio": 0.8, "phase_lag": 0.3},
    "thermal_drift": {"amplitude": 0.005, "tau": 2.0, "channel_ratio": -0.7},
}
# Parameters of each friction law (``law`` key of the friction effect).  The Stribeck law
# uses the keys of EFFECT_DEFAULTS["friction"]; the state laws use the ones listed here.
FRICTION_LAWS = ("stribeck", "lugre", "dahl")
FRICTION_LAW_DEFAULTS: dict[str, dict] = {
    "stribeck": {
        "F_c": 0.02,
        "T_c": 0.002,
        "static_ratio": 1.5,
        "v_s": 2e-3,
        "w_s": 0.02,
        "delta": 2.0,
        "reg": 0.025,
    },
    "lugre": {
        "F_c": 0.02,
        "T_c": 0.002,
        "static_ratio": 1.5,
        "v_s": 2e-3,
        "w_s": 0.02,
        "delta": 2.0,
        "bristle_z": 1e-5,
        "bristle_theta": 1e-4,
        "sigma0_z": None,
        "sigma0_theta": None,
        "zeta_bristle": 0.01,
        "sigma1_z": None,
        "sigma1_theta": None,
        "sigma2_z": 0.0,
        "sigma2_theta": 0.0,
    },
    "dahl": {
        "F_c": 0.02,
        "T_c": 0.002,
        "bristle_z": 1e-5,
        "bristle_theta": 1e-4,
        "sigma0_z": None,
        "sigma0_theta": None,
    },
}
# Extra keys accepted on input (alternative parametrisations).
_EXTRA_KEYS = {
    "frequency_dependent_loss": {"delta_eta_10"},
    "hardening": {"q0_z", "q0_theta"},
}
# Default size of each sizable effect (used as the first guess of noise_equivalent_size).
_DEFAULT_SIZE = {
    "frequency_dependent_loss": 0.09,
    "cm_offset_coupling": 0.085,
    "bias_load": 0.076,
    "hardening": 1.0,
    "friction": 0.02,
    "channel_gain_mismatch": 0.03,
    "mains_pickup": 0.01,
    "thermal_drift": 0.005,
}

# Random-stream identifiers (one independent generator per run and purpose, so that
# switching an effect on never changes the other draws).
_S_INIT, _S_NOISE, _S_CAMERA, _S_PULSE, _S_EFFECT = range(5)


# --------------------------------------------------------------------------------------
# Mechanics
# --------------------------------------------------------------------------------------
def box_inertia(mass: float, box: Sequence[float] = BOX) -> list[float]:
    """Principal moments of inertia of a uniform box about its CM.

    Parameters
    ----------
    mass : float
        Mass in kg.
    box : sequence of 3 floats
        Edge lengths along x, y, z in m.

    Returns
    -------
    list of float
        ``[I_x, I_y, I_z]`` in kg m^2.
    """
    ax, ay, az = box
    return [mass * (ay**2 + az**2) / 12, mass * (ax**2 + az**2) / 12, mass * (ax**2 + ay**2) / 12]


def mass_matrix(mass: float, iy_cm: float, d: float) -> np.ndarray:
    """Planar mass matrix about CJ for ``q = (x, z, theta)``.

    Parameters
    ----------
    mass : float
        Chaser mass (kg).
    iy_cm : float
        Moment of inertia about the CM, y axis (kg m^2).
    d : float
        CM offset along z from CJ (m); the CM is at ``(0, 0, d)``.

    Returns
    -------
    numpy.ndarray
        ``[[m, 0, m d], [0, m, 0], [m d, 0, I_y^CM + m d^2]]``.
    """
    return np.array(
        [[mass, 0.0, mass * d], [0.0, mass, 0.0], [mass * d, 0.0, iy_cm + mass * d * d]]
    )


def _undamped_modes(M: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    w2, vec = linalg.eigh(K, M)
    return np.sqrt(np.maximum(w2, 0.0)) / (2 * np.pi), vec


def _mode_with_max_share(M, K, index):
    """Frequency (Hz) of the undamped mode whose elastic energy is most in DoF ``index``.

    ``K`` is diagonal here; the share of mode ``j`` is ``K_ii v_ij^2 / (v_j^T K v_j)``.
    """
    f, vec = _undamped_modes(M, K)
    share = [
        vec[index, j] ** 2 * K[index, index] / (vec[:, j] @ K @ vec[:, j]) for j in range(len(f))
    ]
    return float(f[int(np.argmax(share))])


class RunPhysics:
    """All the mechanical parameters of one run (plain attribute container).

    Attributes
    ----------
    n : int
        Number of mechanical DoFs (3 for the chaser plus 0-2 support DoFs).
    M, K, C : numpy.ndarray
        Full linear mass, stiffness and damping matrices (n x n).
    S : numpy.ndarray
        3 x n map from coordinates to the joint deflection ``(x, z, theta)``.
    kj, cj : numpy.ndarray
        Joint stiffness and damping per DoF.
    ksup, csup : numpy.ndarray
        Support stiffness/damping matrices (n x n, zero on chaser DoFs).
    qb : numpy.ndarray
        Constant generalised load on the coordinates (bias load).
    hard : tuple or None
        ``(q0_z, q0_theta)`` for hardening (``inf``: linear on that DoF).
    fric : dict or None
        Friction parameters: ``law``, ``dofs`` (the active DoFs, 0: z, 1: theta) and the
        law's per-DoF levels/constants.
    n_fs : int
        Number of friction states (LuGre bristle deflections or Dahl forces, one per active
        DoF) appended to the state after ``[Q, Q']``.
    iz_sup, it_sup : int or None
        Index of the axial / rotational support DoF.
    y0 : numpy.ndarray
        Initial state ``[Q, Q'(, friction states)]`` at latch.
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    @property
    def linear(self) -> bool:
        """True when neither hardening nor friction is on."""
        return self.hard is None and self.fric is None


def build_run_physics(
    k: Sequence[float],
    mass: float = MASS0,
    d: float = D0,
    y0: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.012, math.radians(23.0)),
    *,
    c: Sequence[float] | None = None,
    eta: float = 0.15,
    effects: Mapping[str, dict] | None = None,
) -> RunPhysics:
    """Assemble the physics of one run.

    Parameters
    ----------
    k : sequence of 3 floats
        True ``(k_x, k_z, k_theta)`` in N/m, N/m, N m/rad.
    mass : float
        Chaser mass in kg (box inertia scaled with it).
    d : float
        TRUE CM offset along z (m).
    y0 : sequence of 6 floats
        Chaser state at latch ``(x, z, theta, x', z', theta')``; support DoFs start at rest.
    c : sequence of 3 floats, optional
        True damping ``(c_x, c_z, c_theta)``; default Eq. 8 with ``eta`` or the frequency law.
    eta : float
        Loss factor (Eq. 8) when no frequency law is on.
    effects : mapping, optional
        Resolved effect parameters (see ``EFFECT_DEFAULTS``); only the mechanical ones are used.

    Returns
    -------
    RunPhysics
    """
    eff = dict(effects or {})
    kj = np.asarray(k, dtype=float)
    iy_cm = box_inertia(mass)[1]
    Mc = mass_matrix(mass, iy_cm, d)
    mj = np.diag(Mc).copy()
    fj = np.sqrt(kj / mj) / (2 * np.pi)
    if "frequency_dependent_loss" in eff:
        p = eff["frequency_dependent_loss"]
        eta1 = eta if p.get("eta_1") is None else p["eta_1"]
        alpha = math.log10(p["eta_10"] / eta1)
        etaj = eta1 * fj**alpha
    else:
        etaj = np.full(3, float(eta))
    cj = etaj * np.sqrt(kj * mj) if c is None else np.asarray(c, dtype=float)

    # Support DoFs.
    n = 3
    iz_sup = it_sup = None
    sup_info = None
    if "support_mode" in eff:
        p = eff["support_mode"]
        direction = p["direction"]
        if direction not in ("theta", "z", "both"):
            raise ValueError("support_mode direction must be 'theta', 'z' or 'both'")
        Kc = np.diag(kj)
        sup_info = {}
        if direction in ("theta", "both"):
            f_tilt = _mode_with_max_share(Mc, Kc, 2)
            fs = p["frequency"] if p["frequency"] is not None else p["ratio_to_tilt"] * f_tilt
            js = p["mass_ratio"] * Mc[2, 2]
            ks = js * (2 * np.pi * fs) ** 2
            sup_info["theta"] = {
                "J_s": js,
                "k_s": ks,
                "c_s": 2 * p["zeta"] * math.sqrt(ks * js),
                "f_support_alone_hz": fs,
                "f_tilt_joint_hz": f_tilt,
            }
            it_sup = n
            n += 1
        if direction in ("z", "both"):
            f_ax = _mode_with_max_share(Mc, Kc, 1)
            fz = p["frequency_z"] if p["frequency_z"] is not None else p["ratio_to_axial"] * f_ax
            ms = p["mass_ratio"] * mass
            ksz = ms * (2 * np.pi * fz) ** 2
            sup_info["z"] = {
                "m_s": ms,
                "k_s": ksz,
                "c_s": 2 * p["zeta"] * math.sqrt(ksz * ms),
                "f_support_alone_hz": fz,
                "f_axial_joint_hz": f_ax,
            }
            iz_sup = n
            n += 1
    S = np.zeros((3, n))
    S[:, :3] = np.eye(3)
    M = np.zeros((n, n))
    M[:3, :3] = Mc
    ksup = np.zeros((n, n))
    csup = np.zeros((n, n))
    if it_sup is not None:
        S[2, it_sup] = -1.0
        M[it_sup, it_sup] = sup_info["theta"]["J_s"]
        ksup[it_sup, it_sup] = sup_info["theta"]["k_s"]
        csup[it_sup, it_sup] = sup_info["theta"]["c_s"]
    if iz_sup is not None:
        S[1, iz_sup] = -1.0
        M[iz_sup, iz_sup] = sup_info["z"]["m_s"]
        ksup[iz_sup, iz_sup] = sup_info["z"]["k_s"]
        csup[iz_sup, iz_sup] = sup_info["z"]["c_s"]
    K = S.T @ np.diag(kj) @ S + ksup
    C = S.T @ np.diag(cj) @ S + csup
    if sup_info:
        # coupled undamped mode dominated by each support spring (largest elastic share)
        f_all, vec = _undamped_modes(M, K)
        for key, idx in (("theta", it_sup), ("z", iz_sup)):
            if idx is None:
                continue
            share = [
                ksup[idx, idx] * vec[idx, j] ** 2 / (vec[:, j] @ K @ vec[:, j]) for j in range(n)
            ]
            j = int(np.argmax(share))
            sup_info[key]["f_coupled_support_mode_hz"] = float(f_all[j])
            sup_info[key]["support_energy_share"] = float(share[j])
        sup_info = {k: {kk: float(vv) for kk, vv in v.items()} for k, v in sup_info.items()}

    qb = np.zeros(n)
    if "bias_load" in eff:
        qb[1] = eff["bias_load"]["force"]
        qb[2] = eff["bias_load"]["torque"]

    hard = None
    if "hardening" in eff:
        p = eff["hardening"]
        hard = (p["q0_z"], p["q0_theta"])
        if not (math.isfinite(hard[0]) or math.isfinite(hard[1])):
            hard = None  # h = 0 on both DoFs: linear (an infinite q0 is linear on its DoF)
    fric = None
    if "friction" in eff:
        p = eff["friction"]
        law = p.get("law", "stribeck")
        if law == "stribeck":
            fric = {
                "Fc": (p["F_c"], p["T_c"]),
                "Fs": (p["F_c"] * p["static_ratio"], p["T_c"] * p["static_ratio"]),
                "vs": (p["v_s"], p["w_s"]),
                "vr": (p["v_s"] * p["reg"], p["w_s"] * p["reg"]),
                "delta": float(p["delta"]),
            }
        else:
            # state laws: sigma0 from the effect, sigma1 from the bristle damping ratio on the
            # TRUE diagonal inertia m_j of the run unless given
            s0 = (p["sigma0_z"], p["sigma0_theta"])
            fric = {"Fc": (p["F_c"], p["T_c"]), "sigma0": s0}
            if law == "lugre":
                s1 = []
                for j, axis in enumerate(("z", "theta")):
                    v = p[f"sigma1_{axis}"]
                    if v is None:
                        v = 2 * p["zeta_bristle"] * math.sqrt(s0[j] * mj[j + 1])
                    s1.append(float(v))
                fric.update(
                    {
                        "Fs": (p["F_c"] * p["static_ratio"], p["T_c"] * p["static_ratio"]),
                        "vs": (p["v_s"], p["w_s"]),
                        "delta": float(p["delta"]),
                        "sigma1": tuple(s1),
                        "sigma2": (p["sigma2_z"], p["sigma2_theta"]),
                    }
                )
        fric["law"] = law
        # DoFs (0: z, 1: theta) on which friction acts; a zero level is exactly frictionless
        fric["dofs"] = tuple(j for j in (0, 1) if fric["Fc"][j] > 0)
        if not fric["dofs"]:
            fric = None
    # friction states (bristle deflection for LuGre, force for Dahl), one per active DoF
    n_fs = len(fric["dofs"]) if (fric is not None and fric["law"] != "stribeck") else 0

    y = np.zeros(2 * n + n_fs)  # friction states start at 0 at latch (relaxed bristles)
    y0 = np.asarray(y0, dtype=float)
    y[:3] = y0[:3]
    y[n : n + 3] = y0[3:]
    return RunPhysics(
        n=n,
        M=M,
        K=K,
        C=C,
        S=S,
        kj=kj,
        cj=cj,
        etaj=etaj,
        fj=fj,
        mj=mj,
        mass=mass,
        d=d,
        iy_cm=iy_cm,
        ksup=ksup,
        csup=csup,
        qb=qb,
        hard=hard,
        fric=fric,
        n_fs=n_fs,
        it_sup=it_sup,
        iz_sup=iz_sup,
        sup_info=sup_info,
        y0=y,
    )


def _stribeck(fc, fs, vs, vr, delta, v):
    """Regularised Stribeck friction ``F(v)`` and ``dF/dv`` (scalars, pure math for speed)."""
    a = abs(v) / vs
    ex = math.exp(-(a**delta))
    g = fc + (fs - fc) * ex
    th = math.tanh(v / vr)
    dg = -(fs - fc) * ex * delta * a ** (delta - 1) / vs * math.copysign(1.0, v) if v else 0.0
    return g * th, dg * th + g * (1 - th * th) / vr


def _state_friction(fr: dict, j: int, v: float, z: float):
    """State friction law of DoF slot ``j`` (0: z, 1: theta) at velocity ``v``, state ``z``.

    LuGre (``z`` the bristle deflection): ``z' = v - sigma0 |v| z / g(v)``,
    ``F = sigma0 z + sigma1 z' + sigma2 v``.  Dahl (``z`` the force itself):
    ``z' = sigma0 (v - |v| z / F_c)``, ``F = z``.  Scalars (pure math, for speed).

    Returns
    -------
    tuple
        ``(F, z', dF/dz, dF/dv, dz'/dz, dz'/dv)``.
    """
    s0 = fr["sigma0"][j]
    fc = fr["Fc"][j]
    av = abs(v)
    sg = math.copysign(1.0, v) if v else 0.0
    if fr["law"] == "dahl":
        zd = s0 * (v - av * z / fc)
        return z, zd, 1.0, 0.0, -s0 * av / fc, s0 * (1.0 - sg * z / fc)
    fs, vs, delta = fr["Fs"][j], fr["vs"][j], fr["delta"]
    a = av / vs
    ex = math.exp(-(a**delta))
    g = fc + (fs - fc) * ex
    dg = -(fs - fc) * ex * delta * a ** (delta - 1) / vs * sg if v else 0.0
    zd = v - s0 * av * z / g
    dzd_dz = -s0 * av / g
    dzd_dv = 1.0 - s0 * z * (sg * g - av * dg) / (g * g)
    s1, s2 = fr["sigma1"][j], fr["sigma2"][j]
    return (
        s0 * z + s1 * zd + s2 * v,
        zd,
        s0 + s1 * dzd_dz,
        s1 * dzd_dv + s2,
        dzd_dz,
        dzd_dv,
    )


def _joint_load(p: RunPhysics, dq, dv):
    """Joint load on the stator ``(F_x, F_z, T_y)`` and its partial derivatives.

    The state friction laws (LuGre, Dahl) are not included: their load depends on the
    friction states and is added by the callers through ``_state_friction``.
    """
    L = p.kj * dq + p.cj * dv
    dLdq = p.kj.copy()
    dLdv = p.cj.copy()
    if p.hard is not None:
        for i, q0 in ((1, p.hard[0]), (2, p.hard[1])):
            if not math.isfinite(q0):
                continue  # linear on this DoF
            u = dq[i] / q0
            L[i] = p.kj[i] * q0 * math.sinh(u) + p.cj[i] * dv[i]
            dLdq[i] = p.kj[i] * math.cosh(u)
    if p.fric is not None and p.fric["law"] == "stribeck":
        fr = p.fric
        for j in fr["dofs"]:
            f, df = _stribeck(
                fr["Fc"][j], fr["Fs"][j], fr["vs"][j], fr["vr"][j], fr["delta"], float(dv[j + 1])
            )
            L[j + 1] += f
            dLdv[j + 1] += df
    return L, dLdq, dLdv


def _state_friction_rate(p: RunPhysics) -> float:
    """Largest relaxation rate (1/s) of the friction states, ``sigma0 v_ref / g_min``.

    ``v_ref`` is the larger of the latch velocity and the typical speed of the DoF (1 cm/s,
    0.3 rad/s); ``g_min = min(F_c, F_s)`` (LuGre) or ``F_c`` (Dahl).
    """
    fr = p.fric
    dv0 = p.S @ p.y0[p.n : 2 * p.n]
    rate = 0.0
    for j in fr["dofs"]:
        g = min(fr["Fc"][j], fr["Fs"][j]) if fr["law"] == "lugre" else fr["Fc"][j]
        vref = max(abs(float(dv0[j + 1])), (1e-2, 0.3)[j])
        rate = max(rate, fr["sigma0"][j] * vref / g)
    return rate


def friction_states(p: RunPhysics, y: np.ndarray) -> dict:
    """Friction force and state per active DoF along states ``y`` (2n + n_fs x N).

    Parameters
    ----------
    p : RunPhysics
    y : numpy.ndarray
        States from ``simulate_run``.

    Returns
    -------
    dict
        ``{"z"/"theta": {"v", "F", "state", "state_rate"}}`` for the active DoFs (Stribeck:
        no state; ``state`` is then None).
    """
    if p.fric is None:
        return {}
    n = p.n
    dv = p.S @ y[n : 2 * n]
    out = {}
    fr = p.fric
    for k, j in enumerate(fr["dofs"]):
        v = dv[j + 1]
        if fr["law"] == "stribeck":
            F = np.array(
                [
                    _stribeck(fr["Fc"][j], fr["Fs"][j], fr["vs"][j], fr["vr"][j], fr["delta"], x)[0]
                    for x in v
                ]
            )
            out[("z", "theta")[j]] = {"v": v, "F": F, "state": None, "state_rate": None}
            continue
        z = y[2 * n + k]
        res = np.array(
            [_state_friction(fr, j, float(a), float(b))[:2] for a, b in zip(v, z, strict=True)]
        )
        out[("z", "theta")[j]] = {"v": v, "F": res[:, 0], "state": z, "state_rate": res[:, 1]}
    return out


def friction_element_response(
    p: RunPhysics,
    dof: str,
    t: np.ndarray,
    velocity: Callable[[float], float],
    *,
    state0: float = 0.0,
    rtol: float = 1e-10,
) -> dict:
    """The friction law of one DoF alone, driven by an imposed velocity history.

    The same law functions as the run integration (``_stribeck``, ``_state_friction``); the
    state laws' single state is integrated with ``solve_ivp`` (DOP853).

    Parameters
    ----------
    p : RunPhysics
        Physics with friction on ``dof``.
    dof : {"z", "theta"}
    t : numpy.ndarray
        Increasing sample times (s); the state is ``state0`` at ``t[0]``.
    velocity : callable
        ``v(t)`` (m/s or rad/s) imposed on the DoF's sliding.
    state0 : float
        Initial bristle deflection (LuGre) or force (Dahl).
    rtol : float
        Relative tolerance (absolute: ``rtol`` times the rest deflection / ``F_c``).

    Returns
    -------
    dict
        ``t``, ``v``, ``F`` (friction load on the stator) and ``state`` (None for Stribeck).
    """
    fr = p.fric
    j = {"z": 0, "theta": 1}[dof]
    if fr is None or j not in fr["dofs"]:
        raise ValueError(f"no friction on {dof!r}")
    t = np.asarray(t, dtype=float)
    v = np.array([float(velocity(x)) for x in t])
    if fr["law"] == "stribeck":
        F = np.array(
            [
                _stribeck(fr["Fc"][j], fr["Fs"][j], fr["vs"][j], fr["vr"][j], fr["delta"], x)[0]
                for x in v
            ]
        )
        return {"t": t, "v": v, "F": F, "state": None}

    def rhs(tt, z):
        return [_state_friction(fr, j, float(velocity(tt)), float(z[0]))[1]]

    scale = fr["Fc"][j] / fr["sigma0"][j] if fr["law"] == "lugre" else fr["Fc"][j]
    sol = integrate.solve_ivp(
        rhs,
        (float(t[0]), float(t[-1])),
        [float(state0)],
        method="DOP853",
        rtol=rtol,
        atol=rtol * scale,
        dense_output=True,
    )
    if not sol.success:
        raise RuntimeError(f"integration failed: {sol.message}")
    z = sol.sol(t)[0]
    z[0] = state0
    F = np.array([_state_friction(fr, j, float(a), float(b))[0] for a, b in zip(v, z, strict=True)])
    return {"t": t, "v": v, "F": F, "state": z}


def _measured(p: RunPhysics, Q, V, Z=None):
    """Loads read by the cells, ``(F_z, T_y)``, for state arrays of shape (n, N).

    ``Z`` holds the friction states (n_fs, N) of the state friction laws.
    """
    dq = p.S @ Q
    dv = p.S @ V
    if p.linear:
        L = p.kj[:, None] * dq + p.cj[:, None] * dv
    else:
        L = np.empty_like(dq)
        for j in range(dq.shape[1]):
            L[:, j] = _joint_load(p, dq[:, j], dv[:, j])[0]
        if p.n_fs:
            fr = p.fric
            for k, jd in enumerate(fr["dofs"]):
                L[jd + 1] += [
                    _state_friction(fr, jd, float(a), float(b))[0]
                    for a, b in zip(dv[jd + 1], Z[k], strict=True)
                ]
    Fz = L[1].copy()
    Ty = L[2].copy()
    if p.iz_sup is not None:
        Fz = p.ksup[p.iz_sup, p.iz_sup] * Q[p.iz_sup]
    if p.it_sup is not None:
        Ty = p.ksup[p.it_sup, p.it_sup] * Q[p.it_sup]
    return Fz, Ty


def _state_scale(p: RunPhysics) -> np.ndarray:
    """Typical magnitude of each state component (for the absolute tolerance)."""
    n = p.n
    scale = np.empty(2 * n)
    # positions: translations ~1e-4 m, rotations ~1e-2 rad; velocities ~1e-2 m/s, 0.3 rad/s
    for i in range(3):
        rot = i == 2
        scale[i] = 1e-2 if rot else 1e-4
        scale[n + i] = 0.3 if rot else 1e-2
    # support DoFs: deflection under a typical joint load (0.3 N m, 1 N), velocity at f_s
    for idx, load in ((p.it_sup, 0.3), (p.iz_sup, 1.0)):
        if idx is not None:
            k = p.ksup[idx, idx]
            scale[idx] = load / k
            scale[n + idx] = load / k * math.sqrt(k / p.M[idx, idx])
    if p.n_fs:
        # friction states: the bristle deflection F_c / sigma0 (LuGre) or the force F_c (Dahl)
        fr = p.fric
        extra = [
            fr["Fc"][j] / fr["sigma0"][j] if fr["law"] == "lugre" else fr["Fc"][j]
            for j in fr["dofs"]
        ]
        scale = np.concatenate([scale, extra])
    return scale


def simulate_run(
    p: RunPhysics,
    tau: np.ndarray,
    *,
    rtol: float = 1e-11,
    method: str | None = None,
    dense: bool = False,
):
    """Integrate one post-latch run with ``solve_ivp``.

    Parameters
    ----------
    p : RunPhysics
        From ``build_run_physics``.
    tau : numpy.ndarray
        Times after the latch (s, >= 0, increasing) at which to sample.
    rtol : float
        Relative tolerance; ``atol = rtol * scale`` per state.
    method : str, optional
        Default DOP853; LSODA (analytic Jacobian) when the regularised friction makes the
        system stiff (slope ``F_s / (v_r m_j) > 2000`` 1/s; not with the default friction),
        or when a state friction law relaxes fast (``sigma0 v_ref / g_min > 2e4`` 1/s, see
        ``_state_friction_rate``; not with the default bristles: 1.6e3 and 4.4e3 1/s).
    dense : bool
        Also return the dense-output callable.

    Returns
    -------
    dict
        ``y`` (2n x N states), ``F_z``, ``T_y`` (cell loads), ``sol`` (if ``dense``),
        ``nfev``.
    """
    n = p.n
    Minv = linalg.inv(p.M)
    S = p.S
    ST = S.T
    if p.linear:
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Minv @ p.K
        A[n:, n:] = -Minv @ p.C
        b = np.concatenate([np.zeros(n), Minv @ p.qb])

        def rhs(t, y):
            return A @ y + b

        def jac(t, y):
            return A
    elif not p.n_fs:
        ks, cs, qb = p.ksup, p.csup, p.qb

        def rhs(t, y):
            Q = y[:n]
            V = y[n:]
            L = _joint_load(p, S @ Q, S @ V)[0]
            acc = Minv @ (qb - ST @ L - ks @ Q - cs @ V)
            return np.concatenate([V, acc])

        def jac(t, y):
            Q = y[:n]
            V = y[n:]
            _, dq, dv = _joint_load(p, S @ Q, S @ V)
            J = np.zeros((2 * n, 2 * n))
            J[:n, n:] = np.eye(n)
            J[n:, :n] = -Minv @ (ST @ np.diag(dq) @ S + ks)
            J[n:, n:] = -Minv @ (ST @ np.diag(dv) @ S + cs)
            return J

    else:
        # state friction (LuGre / Dahl): y = [Q, Q', z_f]
        ks, cs, qb = p.ksup, p.csup, p.qb
        fr = p.fric
        dofs = fr["dofs"]
        nf = p.n_fs

        def rhs(t, y):
            Q = y[:n]
            V = y[n : 2 * n]
            dv = S @ V
            L = _joint_load(p, S @ Q, dv)[0]
            zd = np.empty(nf)
            for k, j in enumerate(dofs):
                F, zd[k] = _state_friction(fr, j, float(dv[j + 1]), float(y[2 * n + k]))[:2]
                L[j + 1] += F
            acc = Minv @ (qb - ST @ L - ks @ Q - cs @ V)
            return np.concatenate([V, acc, zd])

        def jac(t, y):
            Q = y[:n]
            V = y[n : 2 * n]
            dv = S @ V
            _, dq, dldv = _joint_load(p, S @ Q, dv)
            J = np.zeros((2 * n + nf, 2 * n + nf))
            J[:n, n : 2 * n] = np.eye(n)
            dFdz = np.zeros((3, nf))
            for k, j in enumerate(dofs):
                _, _, fz, fv, zz, zv = _state_friction(fr, j, float(dv[j + 1]), float(y[2 * n + k]))
                dldv[j + 1] += fv
                dFdz[j + 1, k] = fz
                J[2 * n + k, n : 2 * n] = zv * S[j + 1]
                J[2 * n + k, 2 * n + k] = zz
            J[n : 2 * n, :n] = -Minv @ (ST @ np.diag(dq) @ S + ks)
            J[n : 2 * n, n : 2 * n] = -Minv @ (ST @ np.diag(dldv) @ S + cs)
            J[n : 2 * n, 2 * n :] = -Minv @ ST @ dFdz
            return J

    if method is None:
        method = "DOP853"
        if p.fric is not None and p.fric["law"] == "stribeck":
            # rate of the regularised friction near v = 0 (its "viscous" slope over the inertia)
            rate = max(p.fric["Fs"][j] / p.fric["vr"][j] / p.mj[j + 1] for j in (0, 1))
            if rate > 2000.0:
                method = "LSODA"
        elif p.n_fs and _state_friction_rate(p) > 2e4:
            method = "LSODA"
    t_end = float(tau[-1]) if len(tau) else 0.0
    kw = {}
    if method in ("Radau", "BDF", "LSODA"):
        kw["jac"] = jac
    sol = integrate.solve_ivp(
        rhs,
        (0.0, max(t_end, 1e-9)),
        p.y0,
        method=method,
        rtol=rtol,
        atol=rtol * _state_scale(p),
        dense_output=True,
        **kw,
    )
    if not sol.success:
        raise RuntimeError(f"integration failed: {sol.message}")
    y = sol.sol(tau)
    y[:, tau == 0.0] = p.y0[:, None]
    Fz, Ty = _measured(p, y[:n], y[n : 2 * n], y[2 * n :])
    out = {"y": y, "F_z": Fz, "T_y": Ty, "nfev": sol.nfev}
    if dense:
        out["sol"] = sol.sol
    return out


def closed_form_run(p: RunPhysics, tau: np.ndarray) -> dict:
    """Eigen-solution of the linear system (independent check of ``simulate_run``).

    ``y' = A y + b`` with ``A = [[0, I], [-M^-1 K, -M^-1 C]]``, ``b = [0, M^-1 Q_b]``:
    ``y(t) = y_p + V exp(Lambda t) V^-1 (y0 - y_p)``, ``y_p = -A^-1 b``.

    Parameters
    ----------
    p : RunPhysics
        Linear physics (no hardening, no friction).
    tau : numpy.ndarray
        Times after the latch (s).

    Returns
    -------
    dict
        ``y``, ``F_z``, ``T_y``, ``eigenvalues``.
    """
    if not p.linear:
        raise ValueError("closed_form_run needs a linear system (no hardening/friction)")
    n = p.n
    Minv = linalg.inv(p.M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -Minv @ p.K
    A[n:, n:] = -Minv @ p.C
    b = np.concatenate([np.zeros(n), Minv @ p.qb])
    yp = -linalg.solve(A, b)
    lam, V = linalg.eig(A)
    coef = linalg.solve(V, (p.y0 - yp).astype(complex))
    y = (V @ (coef[:, None] * np.exp(np.outer(lam, tau)))).real + yp[:, None]
    Fz, Ty = _measured(p, y[:n], y[n:])
    return {"y": y, "F_z": Fz, "T_y": Ty, "eigenvalues": lam}


def mechanical_energy(p: RunPhysics, y: np.ndarray) -> np.ndarray:
    """Kinetic plus elastic energy of states ``y`` (2n [+ n_fs] x N).

    The hardening potential and the energy stored in the LuGre bristles / Dahl element are
    included, so that with no bias load the energy cannot increase (passive friction).

    Parameters
    ----------
    p : RunPhysics
    y : numpy.ndarray

    Returns
    -------
    numpy.ndarray
        Energy in J (the bias load's potential ``-Q_b . Q`` is included).
    """
    n = p.n
    Q, V = y[:n], y[n : 2 * n]
    kin = 0.5 * np.einsum("in,ij,jn->n", V, p.M, V)
    dq = p.S @ Q
    el = 0.5 * p.kj[:, None] * dq**2
    if p.hard is not None:
        for i, q0 in ((1, p.hard[0]), (2, p.hard[1])):
            if math.isfinite(q0):
                el[i] = p.kj[i] * q0 * q0 * (np.cosh(dq[i] / q0) - 1)
    sup = 0.5 * np.einsum("in,ij,jn->n", Q, p.ksup, Q)
    e = kin + el.sum(axis=0) + sup - p.qb @ Q
    if p.n_fs:
        # energy stored in the friction element: sigma0 z^2 / 2 (LuGre bristles) or
        # F^2 / (2 sigma0) (Dahl)
        fr = p.fric
        for k, j in enumerate(fr["dofs"]):
            zk = y[2 * n + k]
            s0 = fr["sigma0"][j]
            e = e + (0.5 * s0 * zk**2 if fr["law"] == "lugre" else 0.5 * zk**2 / s0)
    return e


def _modes(p: RunPhysics) -> list[dict]:
    """Damped modes of the linearised system: frequency (Hz) and damping ratio."""
    n = p.n
    Minv = linalg.inv(p.M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -Minv @ p.K
    A[n:, n:] = -Minv @ p.C
    lam = linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    return [
        {
            "f_hz": float(abs(v) / (2 * np.pi)),
            "zeta": float(-v.real / abs(v)),
            "f_damped_hz": float(v.imag / (2 * np.pi)),
        }
        for v in lam
    ]


# --------------------------------------------------------------------------------------
# Noise
# --------------------------------------------------------------------------------------
def noise_model(
    sigma: float,
    *,
    rho: float = 0.5,
    cutoff: float = 150.0,
    order: int = 2,
    fs: float = 1000.0,
    adc_bits: int | None = 14,
    adc_range: float = 10.0,
) -> dict:
    """Parameters of the coloured load-cell noise of one channel.

    Parameters
    ----------
    sigma : float
        Target std of the final noise (N), quantisation included.
    rho : float
        AR(1) coefficient.
    cutoff : float
        Butterworth corner (Hz).
    order : int
        Butterworth order.
    fs : float
        Sampling rate (Hz).
    adc_bits : int or None
        ADC resolution (None: no quantisation).
    adc_range : float
        ADC full scale +-range (N).

    Returns
    -------
    dict
        ``sigma_innovation``, ``sigma_marginal``, ``sigma_white_equivalent``,
        ``lag1_autocorrelation``, ``lsb``, ``sos`` and the other inputs; the spectrum is
        ``noise_psd(model, f)``.
    """
    sos = signal.butter(order, cutoff / (fs / 2), btype="low", output="sos")
    lsb = 2 * adc_range / 2**adc_bits if (adc_bits and sigma > 0) else 0.0
    imp = np.zeros(20000)
    imp[0] = 1.0
    h = signal.sosfilt(sos, signal.lfilter([1.0], [1.0, -rho], imp))
    g2 = float(np.sum(h * h))
    qvar = lsb**2 / 12
    if sigma <= 0:
        sw = 0.0
    else:
        sw = math.sqrt(max(sigma**2 - qvar, 0.25 * sigma**2) / g2)
    marg = math.sqrt(sw * sw * g2 + qvar) if sigma > 0 else 0.0
    r1 = float(sw * sw * np.sum(h[1:] * h[:-1]) / marg**2) if sigma > 0 else 0.0
    we = math.sqrt(sw * sw / (1 - rho) ** 2 + qvar) if sigma > 0 else 0.0
    return {
        "sigma_target": float(sigma),
        "rho": float(rho),
        "cutoff_hz": float(cutoff),
        "order": int(order),
        "fs_hz": float(fs),
        "adc_bits": adc_bits if (adc_bits and sigma > 0) else None,
        "adc_range": float(adc_range),
        "lsb": lsb,
        "sigma_innovation": sw,
        "sigma_marginal": marg,
        "sigma_white_equivalent": we,
        "lag1_autocorrelation": r1,
        "sos": sos.tolist(),
        "psd_definition": (
            "one-sided PSD S1(f) = 2/fs * (sigma_innovation^2 |1/(1 - rho e^-iw)|^2 |H_bw(e^iw)|^2"
            " + lsb^2/12), w = 2 pi f / fs; sigma_white_equivalent^2 = fs/2 * S1(0)"
        ),
    }


def noise_psd(model: dict, f: np.ndarray) -> np.ndarray:
    """One-sided PSD (N^2/Hz) of the noise model at frequencies ``f`` (Hz).

    Parameters
    ----------
    model : dict
        From ``noise_model``.
    f : numpy.ndarray
        Frequencies in Hz.

    Returns
    -------
    numpy.ndarray
    """
    fs = model["fs_hz"]
    w = 2 * np.pi * np.asarray(f, dtype=float) / fs
    _, hb = signal.sosfreqz(np.asarray(model["sos"]), worN=w)
    har = 1.0 / (1 - model["rho"] * np.exp(-1j * w))
    s2 = model["sigma_innovation"] ** 2 * np.abs(har * hb) ** 2 + model["lsb"] ** 2 / 12
    return 2.0 * s2 / fs


def _make_noise(model: dict, n: int, rng: np.random.Generator) -> np.ndarray:
    burn = 1000
    w = rng.standard_normal(n + burn) * model["sigma_innovation"]
    e = signal.lfilter([1.0], [1.0, -model["rho"]], w)
    return signal.sosfilt(np.asarray(model["sos"]), e)[burn:]


def _quantise(x: np.ndarray, model: dict) -> np.ndarray:
    if not model["adc_bits"]:
        return x
    lsb = model["lsb"]
    top = 2 ** (model["adc_bits"] - 1)
    return np.clip(np.round(x / lsb), -top, top - 1) * lsb


# --------------------------------------------------------------------------------------
# Effects
# --------------------------------------------------------------------------------------
def _resolve_effects(effects, eta: float) -> dict[str, dict]:
    if isinstance(effects, str):
        effects = [effects]
    if isinstance(effects, Mapping):
        items = list(effects.items())
    else:
        items = [(name, None) for name in effects]
    out: dict[str, dict] = {}
    for name, params in items:
        if name not in EFFECT_DEFAULTS:
            raise ValueError(f"unknown effect {name!r}; known: {sorted(EFFECT_DEFAULTS)}")
        params = dict(params or {})
        defaults = EFFECT_DEFAULTS[name]
        if name == "friction":
            law = params.get("law", "stribeck")
            if law not in FRICTION_LAWS:
                raise ValueError(f"friction law must be one of {FRICTION_LAWS}, got {law!r}")
            defaults = {**FRICTION_LAW_DEFAULTS[law], "law": law}
        allowed = set(defaults) | _EXTRA_KEYS.get(name, set())
        bad = set(params) - allowed
        if bad:
            raise ValueError(f"unknown parameter(s) {sorted(bad)} for effect {name!r}")
        p = dict(defaults)
        p.update({k: v for k, v in params.items() if k not in _EXTRA_KEYS.get(name, set())})
        if name == "frequency_dependent_loss":
            if p["eta_1"] is None:
                p["eta_1"] = float(eta)
            if "delta_eta_10" in params:
                p["eta_10"] = p["eta_1"] + params["delta_eta_10"]
            if p["eta_10"] <= 0:
                raise ValueError("eta_10 must be positive")
            p["alpha"] = math.log10(p["eta_10"] / p["eta_1"])
        if name == "hardening":
            h = p["h"]
            q0 = {}
            for axis, ref in (("z", p["z_ref"]), ("theta", p["theta_ref"])):
                hk = h if p[f"h_{axis}"] is None else p[f"h_{axis}"]
                if not hk >= 0:
                    raise ValueError(f"hardening: h_{axis} must be >= 0")
                q = params.get(f"q0_{axis}")
                if q is None:
                    q = ref / math.sqrt(hk) if hk > 0 else math.inf
                else:
                    if not q > 0:
                        raise ValueError(f"hardening: q0_{axis} must be > 0 (inf: linear)")
                    hk = (ref / q) ** 2
                q0[axis] = float(q)
                p[f"h_{axis}"] = float(hk)
            p["q0_z"], p["q0_theta"] = q0["z"], q0["theta"]
        if name == "friction":
            if not (p["F_c"] >= 0 and p["T_c"] >= 0):
                raise ValueError("friction: F_c and T_c must be >= 0")
            if p["law"] != "stribeck":
                for axis, level in (("z", p["F_c"]), ("theta", p["T_c"])):
                    if p[f"sigma0_{axis}"] is None:
                        if not p[f"bristle_{axis}"] > 0:
                            raise ValueError(f"friction: bristle_{axis} must be > 0")
                        p[f"sigma0_{axis}"] = level / p[f"bristle_{axis}"]
                    if level > 0 and not p[f"sigma0_{axis}"] > 0:
                        raise ValueError(f"friction: sigma0_{axis} must be > 0")
            if p["law"] == "lugre" and not p["static_ratio"] > 0:
                raise ValueError("friction: static_ratio must be > 0 (g(v) > 0)")
        out[name] = {
            k: (float(v) if isinstance(v, (int, float, np.floating)) else v) for k, v in p.items()
        }
    return out


def sized_effect(effect: str, size: float) -> dict[str, dict]:
    """Effect parameters for a given size (0 = no effect).

    Sizes: ``frequency_dependent_loss``: ``eta_10 - eta_1``; ``cm_offset_coupling``:
    ``|d_true|`` with ``d_true = -size``, ``d_declared = 0``; ``bias_load``: force (N);
    ``hardening``: ``h``; ``friction``: ``F_c`` (N) with ``T_c = 0.1 m * F_c``;
    ``channel_gain_mismatch``: ``g``; ``mains_pickup``, ``thermal_drift``: amplitude (N).

    Parameters
    ----------
    effect : str
    size : float

    Returns
    -------
    dict
        ``{effect: params}`` ready for ``generate``.
    """
    s = float(size)
    table = {
        "frequency_dependent_loss": {"delta_eta_10": s},
        "cm_offset_coupling": {"d_true": -s, "d_declared": 0.0},
        "bias_load": {"force": s, "torque": 0.0},
        "hardening": {"h": s},
        "friction": {"F_c": s, "T_c": 0.1 * s},
        "channel_gain_mismatch": {"g": s},
        "mains_pickup": {"amplitude": s},
        "thermal_drift": {"amplitude": s},
    }
    if effect not in table:
        raise ValueError(f"effect {effect!r} has no scalar size (sizable: {sorted(table)})")
    return {effect: table[effect]}


# --------------------------------------------------------------------------------------
# Campaign assembly
# --------------------------------------------------------------------------------------
def _per_run(value, runs: int, name: str):
    if value is None:
        return [None] * runs
    if isinstance(value, (int, float)):
        return [float(value)] * runs
    value = list(value)
    if len(value) != runs:
        raise ValueError(f"{name} must have one entry per run ({runs}), got {len(value)}")
    return value


def _triple(v, name):
    if isinstance(v, Mapping):
        keys = {"x": ("k_x", "c_x"), "z": ("k_z", "c_z"), "t": ("k_theta", "c_theta")}
        out = []
        for axis in ("x", "z", "t"):
            found = [v[k] for k in keys[axis] if k in v]
            if not found:
                raise ValueError(f"{name}: missing entry for axis {axis}")
            out.append(float(found[0]))
        return out
    v = [float(a) for a in v]
    if len(v) != 3:
        raise ValueError(f"{name}: need 3 values (x, z, theta)")
    return v


def _per_run_triples(value, runs: int, name: str) -> list:
    """None, one triple/mapping for all runs, or one (triple, mapping or None) per run."""
    if value is None or isinstance(value, Mapping):
        return [value] * runs
    items = list(value)
    if len(items) == 3 and all(np.ndim(v) == 0 and not isinstance(v, Mapping) for v in items):
        return [items] * runs
    return _per_run(items, runs, name)


def _rng(seed: int, run: int, stream: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), int(run), int(stream)])


def _draw_initial(rng: np.random.Generator) -> list[float]:
    sx, st = rng.choice([-1.0, 1.0], size=2)
    vx = sx * rng.uniform(2e-3, 7e-3)
    vz = rng.uniform(8e-3, 16e-3)
    vt = st * math.radians(rng.uniform(8.0, 25.0))
    x0 = rng.uniform(-1e-4, 1e-4)
    z0 = rng.uniform(-1e-4, 1e-4)
    t0 = math.radians(rng.uniform(-0.2, 0.2))
    return [float(x0), float(z0), float(t0), float(vx), float(vz), float(vt)]


def _config(
    effects=(),
    *,
    runs=6,
    masses=None,
    designs=None,
    k_true=None,
    c_true=None,
    noise=0.004,
    noise_rho=0.5,
    noise_cutoff=150.0,
    noise_order=2,
    adc_bits=14,
    adc_range=10.0,
    seed=0,
    duration=3.0,
    latch_time=0.5,
    load_rate=1000.0,
    camera_rate=10.0,
    camera_noise=CAMERA_NOISE,
    camera_jitter=0.005,
    camera_drop=0.03,
    camera_rows="nominal",
    camera=True,
    eta=0.15,
    cm_declared=D0,
    initial_states=None,
    offsets=(0.0, 0.0),
    contact_pulse=True,
    name=None,
    rtol=1e-11,
    method=None,
):
    runs = int(runs)
    if not isinstance(camera, (bool, np.bool_)):
        raise ValueError("camera must be True or False")
    if not 0 < float(camera_rate) <= 1e6:
        raise ValueError("camera_rate must be in (0, 1e6] Hz (written even without a camera)")
    if runs < 1:
        raise ValueError("runs must be >= 1")
    if camera_rows not in ("nominal", "actual"):
        raise ValueError("camera_rows must be 'nominal' or 'actual'")
    eff = _resolve_effects(effects, eta)
    masses_l = [MASS0 if m is None else float(m) for m in _per_run(masses, runs, "masses")]
    if designs is None:
        designs_l = [dict(PROTOTYPE_DESIGN) for _ in range(runs)]
    elif isinstance(designs, Mapping):
        designs_l = [dict(designs) for _ in range(runs)]
    else:
        designs_l = [dict(d) for d in _per_run(designs, runs, "designs")]
    for dsg in designs_l:
        bad = set(dsg) - set(PROTOTYPE_DESIGN)
        if bad or len(dsg) != 6:
            raise ValueError(f"a design needs exactly the keys {sorted(PROTOTYPE_DESIGN)}")
    k_l = _per_run_triples(k_true, runs, "k_true")
    for i in range(runs):
        if k_l[i] is None:
            if {k: float(v) for k, v in designs_l[i].items()} != PROTOTYPE_DESIGN:
                raise ValueError(f"run {i + 1}: k_true is required for a non-prototype design")
            k_l[i] = list(K_PROTOTYPE)
        else:
            k_l[i] = _triple(k_l[i], "k_true")
    c_l = _per_run_triples(c_true, runs, "c_true")
    c_l = [None if c is None else _triple(c, "c_true") for c in c_l]
    lt = [float(v) for v in _per_run(latch_time, runs, "latch_time")]
    noise_pair = (float(noise), float(noise)) if np.ndim(noise) == 0 else tuple(map(float, noise))
    if len(noise_pair) != 2:
        raise ValueError("noise: a float or one value per channel")
    if "cm_offset_coupling" in eff:
        d_true = eff["cm_offset_coupling"]["d_true"]
        d_decl = eff["cm_offset_coupling"]["d_declared"]
    else:
        d_true = d_decl = float(cm_declared)
    init = _per_run(initial_states, runs, "initial_states") if initial_states is not None else None
    return {
        "effects": eff,
        "runs": runs,
        "masses": masses_l,
        "designs": designs_l,
        "k": k_l,
        "c": c_l,
        "noise": noise_pair,
        "noise_rho": float(noise_rho),
        "noise_cutoff": float(noise_cutoff),
        "noise_order": int(noise_order),
        "adc_bits": adc_bits,
        "adc_range": float(adc_range),
        "seed": int(seed),
        "duration": float(duration),
        "latch_time": lt,
        "load_rate": float(load_rate),
        "camera_rate": float(camera_rate),
        "camera_noise": tuple(float(v) for v in camera_noise),
        "camera_jitter": float(camera_jitter),
        "camera_drop": float(camera_drop),
        "camera_rows": camera_rows,
        "camera": bool(camera),
        "eta": float(eta),
        "d_true": float(d_true),
        "d_declared": float(d_decl),
        "initial_states": init,
        "offsets": tuple(float(v) for v in offsets),
        "contact_pulse": bool(contact_pulse),
        "name": name,
        "rtol": float(rtol),
        "method": method,
    }


def _friction_truth(p: RunPhysics) -> dict | None:
    """Plain description of the run's friction law and its resolved per-DoF constants.

    Per-DoF values are lists ``[z, theta]`` (N, m/s, N/m... on z; N m, rad/s, N m/rad... on
    theta); ``dofs`` names the DoFs with a nonzero level.
    """
    fr = p.fric
    if fr is None:
        return None
    out = {
        "law": fr["law"],
        "dofs": [("z", "theta")[j] for j in fr["dofs"]],
        "F_c": float(fr["Fc"][0]),
        "T_c": float(fr["Fc"][1]),
    }
    if fr["law"] in ("stribeck", "lugre"):
        out["F_s"] = float(fr["Fs"][0])
        out["T_s"] = float(fr["Fs"][1])
        out["v_s"] = float(fr["vs"][0])
        out["w_s"] = float(fr["vs"][1])
        out["delta"] = float(fr["delta"])
    if fr["law"] == "stribeck":
        out["v_r"] = float(fr["vr"][0])
        out["w_r"] = float(fr["vr"][1])
        return out
    s0 = [float(v) for v in fr["sigma0"]]
    out["sigma0"] = s0
    out["rest_deflection"] = [
        fr["Fc"][j] / s0[j] if fr["Fc"][j] > 0 else 0.0 for j in (0, 1)
    ]  # F_c / sigma0: bristle (LuGre) or Dahl deflection at the Coulomb level
    if fr["law"] == "lugre":
        s1 = [float(v) for v in fr["sigma1"]]
        out["sigma1"] = s1
        out["sigma2"] = [float(v) for v in fr["sigma2"]]
        # sigma1 |v| <= 4 g(v) makes the element passive; g >= min(F_c, F_s).  Per active
        # DoF; None: passive at any speed (sigma1 = 0)
        out["passive_below_speed"] = {
            ("z", "theta")[j]: (4 * min(fr["Fc"][j], fr["Fs"][j]) / s1[j] if s1[j] > 0 else None)
            for j in fr["dofs"]
        }
    out["state_rate_max_per_s"] = float(_state_friction_rate(p))
    return out


def _simulate_campaign(cfg: dict, *, with_noise: bool, with_camera: bool) -> tuple[list, list]:
    """Simulate every run of a configuration; returns per-run arrays and truth."""
    fs = cfg["load_rate"]
    eff = cfg["effects"]
    out = []
    nm = [
        noise_model(
            s,
            rho=cfg["noise_rho"],
            cutoff=cfg["noise_cutoff"],
            order=cfg["noise_order"],
            fs=fs,
            adc_bits=cfg["adc_bits"],
            adc_range=cfg["adc_range"],
        )
        for s in cfg["noise"]
    ]
    for i in range(cfg["runs"]):
        tl = cfg["latch_time"][i]
        n_samples = int(round((tl + cfg["duration"]) * fs)) + 1
        t = np.arange(n_samples) / fs
        il = int(np.searchsorted(t, tl - 1e-9 / fs))
        if il >= n_samples or il < 1:
            raise ValueError("latch_time must lie inside the record (after its first sample)")
        tau = t[il:] - tl
        tau[0] = max(tau[0], 0.0)
        y0 = _draw_initial(_rng(cfg["seed"], i, _S_INIT))
        if cfg["initial_states"] is not None and cfg["initial_states"][i] is not None:
            y0 = [float(v) for v in cfg["initial_states"][i]]
        phys = build_run_physics(
            cfg["k"][i],
            cfg["masses"][i],
            cfg["d_true"],
            y0,
            c=cfg["c"][i],
            eta=cfg["eta"],
            effects=eff,
        )
        sim = simulate_run(phys, tau, rtol=cfg["rtol"], method=cfg["method"], dense=with_camera)
        Fz = np.zeros(n_samples)
        Ty = np.zeros(n_samples)
        Fz[il:] = sim["F_z"]
        Ty[il:] = sim["T_y"]
        ch0 = Fz / 2 + Ty / B_LC
        ch1 = Fz / 2 - Ty / B_LC
        # contact pulse before the latch
        pulse = None
        if cfg["contact_pulse"]:
            r = _rng(cfg["seed"], i, _S_PULSE)
            scale = min(1.0, tl / 0.5)
            dur = r.uniform(0.020, 0.040) * scale
            gap = r.uniform(0.050, 0.150) * scale
            amp = r.uniform(0.2, 0.5, size=2)
            t_end = tl - gap
            t0 = t_end - dur
            sel = (t >= t0) & (t <= t_end)
            shape = np.sin(np.pi * (t[sel] - t0) / dur)
            ch0[sel] += amp[0] * shape
            ch1[sel] += amp[1] * shape
            pulse = {"t_start": float(t0), "duration": float(dur), "amplitude": amp.tolist()}
        if "channel_gain_mismatch" in eff:
            ch0 = ch0 * (1 + eff["channel_gain_mismatch"]["g"])
        ch0 = ch0 + cfg["offsets"][0]
        ch1 = ch1 + cfg["offsets"][1]
        extra = {}
        if "thermal_drift" in eff:
            p = eff["thermal_drift"]
            drift = p["amplitude"] * (1 - np.exp(-t / p["tau"]))
            ch0 = ch0 + drift
            ch1 = ch1 + p["channel_ratio"] * drift
        if "mains_pickup" in eff:
            p = eff["mains_pickup"]
            phase = float(_rng(cfg["seed"], i, _S_EFFECT).uniform(0, 2 * np.pi))
            w = 2 * np.pi * p["frequency"] * t
            ch0 = ch0 + p["amplitude"] * np.sin(w + phase)
            ch1 = ch1 + p["channel_ratio"] * p["amplitude"] * np.sin(w + phase + p["phase_lag"])
            extra["mains_phase"] = phase
        if with_noise:
            rn = _rng(cfg["seed"], i, _S_NOISE)
            chans = []
            for c, (x, m) in enumerate(((ch0, nm[0]), (ch1, nm[1]))):
                if m["sigma_target"] > 0:
                    x = _quantise(x + _make_noise(m, n_samples, rn), m)
                chans.append(x)
                del c
            ch0, ch1 = chans
        cam = None
        if with_camera and cfg["camera"]:
            cam = _camera(cfg, i, t, tl, y0, phys, sim["sol"], tau[-1])
        elif with_camera:
            # no camera on the bench: the pose columns are written, empty (NaN on every row)
            cam = {
                "array": np.full((n_samples, 3), np.nan),
                "frames": 0,
                "dropped": 0,
                "dropped_rows": [],
                "rows": [],
                "times_actual": [],
            }
        runtruth = {
            "id": f"run{i + 1:02d}",
            "latch_time": tl,
            "latch_index": il,
            "k": phys.kj.tolist(),
            "c": phys.cj.tolist(),
            "eta": phys.etaj.tolist(),
            "f_uncoupled_hz": phys.fj.tolist(),
            "modes": _modes(phys),
            "mass": phys.mass,
            "inertia_cm": box_inertia(phys.mass),
            "d_true": phys.d,
            "mass_matrix": phys.M[:3, :3].tolist(),
            "initial_state": y0,
            "design": cfg["designs"][i],
            "contact_pulse": pulse,
            "support": phys.sup_info,
            "friction": _friction_truth(phys),
            "nfev": int(sim["nfev"]),
            **extra,
        }
        out.append(
            {
                "t": t,
                "ch0": ch0,
                "ch1": ch1,
                "il": il,
                "camera": cam,
                "truth": runtruth,
                "phys": phys,
            }
        )
    return out, nm


def _camera(cfg, i, t, tl, y0, phys, sol, tau_max):
    fs = cfg["load_rate"]
    rng = _rng(cfg["seed"], i, _S_CAMERA)
    period = 1.0 / cfg["camera_rate"]
    phase = rng.uniform(0, period)
    tk = np.arange(phase, t[-1] + 1e-12, period)
    jit = rng.uniform(-cfg["camera_jitter"], cfg["camera_jitter"], size=tk.size)
    keep = rng.uniform(size=tk.size) >= cfg["camera_drop"]
    noise = rng.standard_normal((3, tk.size)) * np.array(cfg["camera_noise"])[:, None]
    ta = np.clip(tk + jit, 0.0, t[-1])
    stamp = tk if cfg["camera_rows"] == "nominal" else ta
    rows = np.clip(np.round(stamp * fs).astype(int), 0, t.size - 1)
    pose = np.empty((3, tk.size))
    n = phys.n
    for j, tj in enumerate(ta):
        if tj < tl:
            pose[:, j] = np.asarray(y0[:3]) + np.asarray(y0[3:]) * (tj - tl)
        else:
            Q = sol(min(tj - tl, tau_max))[:n]
            pose[:, j] = Q[:3]  # chaser pose relative to the laboratory
    pose = pose + noise
    cam = np.full((t.size, 3), np.nan)
    cam[rows[keep]] = pose[:, keep].T
    return {
        "array": cam,
        "frames": int(tk.size),
        "dropped": int((~keep).sum()),
        "dropped_rows": rows[~keep].tolist(),
        "rows": rows[keep].tolist(),
        "times_actual": ta[keep].tolist(),
    }


def _fmt_num(v):
    v = float(v)
    return int(v) if v.is_integer() and abs(v) < 1e9 else v


def _write_campaign(folder, cfg, sims):
    os.makedirs(folder, exist_ok=True)
    # top level: the Table 2 prototype and the 2.3 kg box; runs that differ get overrides
    top_design = {k: _fmt_num(v) for k, v in PROTOTYPE_DESIGN.items()}
    m0 = MASS0
    runs_yaml = []
    for i, s in enumerate(sims):
        rid = s["truth"]["id"]
        entry = {"id": rid, "file": f"{rid}.csv", "latch_time": _fmt_num(s["truth"]["latch_time"])}
        dsg = {k: _fmt_num(v) for k, v in cfg["designs"][i].items()}
        if dsg != top_design:
            entry["joint"] = dsg
        if cfg["masses"][i] != m0:
            entry["chaser"] = {
                "mass": cfg["masses"][i],
                "inertia_cm": box_inertia(cfg["masses"][i]),
            }
        runs_yaml.append(entry)
        data = np.column_stack([s["t"], s["ch0"], s["ch1"], s["camera"]["array"]]) + 0.0  # no -0
        with open(os.path.join(folder, f"{rid}.csv"), "w", encoding="ascii", newline="\n") as fh:
            np.savetxt(
                fh,
                data,
                fmt=["%.9g", "%.10g", "%.10g", "%.10g", "%.10g", "%.10g"],
                delimiter=",",
                header="t_s,F_ch0_N,F_ch1_N,x_m,z_m,theta_rad",
                comments="",
            )
    doc = {
        "name": cfg["name"] or f"independent-bench-seed{cfg['seed']}",
        "joint": top_design,
        "chaser": {
            "mass": m0,
            "inertia_cm": box_inertia(m0),
            "cm_offset": [0.0, 0.0, cfg["d_declared"]],
        },
        "loss_factor": cfg["eta"],
        "sensors": {
            "load_cell_spacing": B_LC,
            "load_rate": _fmt_num(cfg["load_rate"]),
            "camera_rate": _fmt_num(cfg["camera_rate"]),
        },
        "runs": runs_yaml,
    }
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)
    with open(os.path.join(folder, "campaign.yaml"), "w", encoding="ascii", newline="\n") as fh:
        fh.write(text)


def generate(
    folder: str | os.PathLike,
    effects: Mapping[str, dict] | Sequence[str] = (),
    *,
    runs: int = 6,
    masses: Sequence[float] | float | None = None,
    designs: Sequence[Mapping] | Mapping | None = None,
    k_true=None,
    c_true=None,
    noise: float | Sequence[float] = 0.004,
    noise_rho: float = 0.5,
    noise_cutoff: float = 150.0,
    noise_order: int = 2,
    adc_bits: int | None = 14,
    adc_range: float = 10.0,
    seed: int = 0,
    duration: float = 3.0,
    latch_time: float | Sequence[float] = 0.5,
    load_rate: float = 1000.0,
    camera_rate: float = 10.0,
    camera_noise: Sequence[float] = CAMERA_NOISE,
    camera_jitter: float = 0.005,
    camera_drop: float = 0.03,
    camera_rows: str = "nominal",
    camera: bool = True,
    eta: float = 0.15,
    cm_declared: float = D0,
    initial_states: Sequence[Sequence[float]] | None = None,
    offsets: Sequence[float] = (0.0, 0.0),
    contact_pulse: bool = True,
    name: str | None = None,
    rtol: float = 1e-11,
    method: str | None = None,
) -> dict:
    """Write a campaign folder (campaign.yaml + one CSV per run) and return the truth.

    Parameters
    ----------
    folder : path
        Output folder (created; existing run files are overwritten).
    effects : mapping or sequence of str
        Effects to switch on: names (defaults of ``EFFECT_DEFAULTS``) or ``{name: params}``.
        None of them is declared in campaign.yaml.
    runs : int
        Number of runs.
    masses : float or sequence, optional
        Per-run chaser masses (kg), inertia scaled at fixed geometry; default 2.3.
    designs : mapping or sequence of mappings, optional
        Per-run joint designs ``{d_e, d_i, b, t (mm), H (Shore A), eps_r (%)}``, written as
        per-run ``joint:`` overrides; default the Table 2 prototype.
    k_true : triple, mapping or per-run sequence, optional
        True ``(k_x, k_z, k_theta)``; required for non-prototype designs.
    c_true : triple, mapping or per-run sequence, optional
        True damping; default Eq. 8 (``eta`` or the frequency law) on the true mass properties.
    noise : float or (float, float)
        Std (N) of the final load-cell noise per channel (0: no noise and no quantisation).
    noise_rho, noise_cutoff, noise_order, adc_bits, adc_range
        Noise chain: AR(1) coefficient, Butterworth corner (Hz) and order, ADC bits and range.
    seed : int
        Seed; same seed and arguments give byte-identical files.
    duration : float
        Post-latch duration (s); the record is ``latch_time + duration`` long.
    latch_time : float or sequence
        Latch instant(s) (s).
    load_rate, camera_rate : float
        Sampling rates (Hz).
    camera_noise : (float, float, float)
        Pose noise std on x (m), z (m), theta (rad).
    camera_jitter : float
        Half-width of the uniform frame-time jitter (s).
    camera_drop : float
        Probability of a dropped frame.
    camera_rows : {"nominal", "actual"}
        Row a frame is written on: nearest the nominal frame time (default; the jitter is an
        unlogged timing error, the pose belongs to ``t_k + jitter``) or nearest the actual,
        jittered time (irregular row spacing, pose error only from the 0.5 ms rounding).
    camera : bool
        False: no camera on the bench; the pose columns stay in the header but hold NaN on
        every row, ``camera_rate`` is still written (the format requires a value in
        (0, 1e6] Hz) and the truth says ``camera.present = False``.  The loads are the same
        as with the camera (same seed).
    eta : float
        Loss factor, written as ``loss_factor`` and used for the true damping.
    cm_declared : float
        Declared (and, unless ``cm_offset_coupling`` is on, true) CM offset along z (m).
    initial_states : per-run sequence of 6 floats, optional
        ``(x, z, theta, x', z', theta')`` at latch; default random around Eq. 18.
    offsets : (float, float)
        Constant channel offsets (N).
    contact_pulse : bool
        Add the pre-latch contact pulse.
    name : str, optional
        Campaign name.
    rtol : float
        Integration tolerance.
    method : str, optional
        solve_ivp method (default DOP853; LSODA for stiff friction, see ``simulate_run``).

    Returns
    -------
    dict
        The truth: ``effects`` (resolved parameters), ``runs`` (per run: k, c, eta, modes,
        mass properties, initial state, contact pulse, ``friction`` (law and constants, None
        without friction), camera drops...), ``camera`` (``present``, nominal ``rate``,
        noise, jitter...), ``noise`` (per-channel
        model incl. ``sigma_marginal`` and ``sigma_white_equivalent``), ``sigma_white_equivalent``
        (RMS over channels), ``cm_offset`` (true, declared), ``seed``, ``folder``.
    """
    cfg = _config(
        effects,
        runs=runs,
        masses=masses,
        designs=designs,
        k_true=k_true,
        c_true=c_true,
        noise=noise,
        noise_rho=noise_rho,
        noise_cutoff=noise_cutoff,
        noise_order=noise_order,
        adc_bits=adc_bits,
        adc_range=adc_range,
        seed=seed,
        duration=duration,
        latch_time=latch_time,
        load_rate=load_rate,
        camera_rate=camera_rate,
        camera_noise=camera_noise,
        camera_jitter=camera_jitter,
        camera_drop=camera_drop,
        camera_rows=camera_rows,
        camera=camera,
        eta=eta,
        cm_declared=cm_declared,
        initial_states=initial_states,
        offsets=offsets,
        contact_pulse=contact_pulse,
        name=name,
        rtol=rtol,
        method=method,
    )
    sims, nm = _simulate_campaign(cfg, with_noise=True, with_camera=True)
    _write_campaign(os.fspath(folder), cfg, sims)
    runs_truth = []
    for s in sims:
        rt = dict(s["truth"])
        rt["camera_frames"] = s["camera"]["frames"]
        rt["camera_dropped"] = s["camera"]["dropped"]
        rt["camera_dropped_rows"] = s["camera"]["dropped_rows"]
        rt["camera_rows"] = s["camera"]["rows"]
        rt["camera_times_actual"] = s["camera"]["times_actual"]
        runs_truth.append(rt)
    we = [m["sigma_white_equivalent"] for m in nm]
    return {
        "folder": os.fspath(folder),
        "seed": cfg["seed"],
        "effects": cfg["effects"],
        "cm_offset": {"d_true": cfg["d_true"], "d_declared": cfg["d_declared"]},
        "loss_factor_declared": cfg["eta"],
        "noise": {"ch0": nm[0], "ch1": nm[1]},
        "sigma_white_equivalent": float(math.sqrt(np.mean(np.square(we)))),
        "sigma_marginal": float(math.sqrt(np.mean(np.square([m["sigma_marginal"] for m in nm])))),
        "camera": {
            "present": cfg["camera"],
            "rate": cfg["camera_rate"],
            "noise": list(cfg["camera_noise"]),
            "jitter": cfg["camera_jitter"],
            "drop_probability": cfg["camera_drop"],
            "rows": cfg["camera_rows"],
        },
        "offsets": list(cfg["offsets"]),
        "duration": cfg["duration"],
        "load_rate": cfg["load_rate"],
        "runs": runs_truth,
    }


def clean_campaign(folder: str | os.PathLike, **kwargs) -> dict:
    """A campaign with no effect (coloured noise and camera imperfections only).

    Parameters
    ----------
    folder : path
    **kwargs
        Passed to ``generate``.

    Returns
    -------
    dict
        Truth.
    """
    return generate(folder, (), **kwargs)


# --------------------------------------------------------------------------------------
# Noise-equivalent size
# --------------------------------------------------------------------------------------
def _post_latch_records(effects, seed, kw) -> list[np.ndarray]:
    cfg = _config(effects, seed=seed, **kw)
    sims, nm = _simulate_campaign(cfg, with_noise=False, with_camera=False)
    return [np.concatenate([s["ch0"][s["il"] :], s["ch1"][s["il"] :]]) for s in sims], nm


def effect_contribution_rms(effect: str, size: float, seed: int = 0, **campaign_kwargs) -> float:
    """RMS (N) of (record with ``sized_effect(effect, size)``) - (record at size 0).

    Noise-free, post-latch samples of both channels of all runs.

    Parameters
    ----------
    effect : str
    size : float
    seed : int
    **campaign_kwargs
        As for ``generate`` (``noise`` is not applied).

    Returns
    -------
    float
    """
    base, _ = _post_latch_records(sized_effect(effect, 0.0), seed, campaign_kwargs)
    withe, _ = _post_latch_records(sized_effect(effect, size), seed, campaign_kwargs)
    diff = np.concatenate([a - b for a, b in zip(withe, base, strict=True)])
    return float(np.sqrt(np.mean(diff**2)))


def noise_equivalent_size(
    effect: str,
    seed: int = 0,
    *,
    sigma: str | float = "white_equivalent",
    tol: float = 1e-3,
    **campaign_kwargs,
) -> float:
    """Effect size whose noise-free RMS contribution equals the noise sigma.

    The contribution is the RMS over runs and both channels of the post-latch samples of
    (record with ``sized_effect(effect, s)``) - (record with ``sized_effect(effect, 0)``),
    both noise-free, same seed (same initial states).  Root found by a safeguarded secant
    iteration in log-log coordinates (exact in one step for effects linear in their size).

    Parameters
    ----------
    effect : str
        A sizable effect (see ``sized_effect``).
    seed : int
    sigma : "white_equivalent", "marginal" or float
        Target: the campaign noise's white-equivalent sigma (RMS over the two channels,
        default), its marginal std, or a value in N.
    tol : float
        Relative tolerance on the RMS match.
    **campaign_kwargs
        As for ``generate`` (``noise`` sets the target sigma).

    Returns
    -------
    float
        The size (units of ``sized_effect``).
    """
    kw = dict(campaign_kwargs)
    base, nm = _post_latch_records(sized_effect(effect, 0.0), seed, kw)
    if isinstance(sigma, str):
        key = {"white_equivalent": "sigma_white_equivalent", "marginal": "sigma_marginal"}[sigma]
        target = math.sqrt(np.mean([m[key] ** 2 for m in nm]))
    else:
        target = float(sigma)
    if not target > 0:
        raise ValueError("the target sigma is zero (noise = 0?)")

    def rms(s):
        w, _ = _post_latch_records(sized_effect(effect, s), seed, kw)
        d = np.concatenate([a - b for a, b in zip(w, base, strict=True)])
        return float(np.sqrt(np.mean(d**2)))

    s = _DEFAULT_SIZE[effect]
    r = rms(s)
    lo = hi = None  # (size, rms) brackets
    prev = None
    for _ in range(60):
        if r <= 0:
            s *= 10
            r = rms(s)
            continue
        if abs(r / target - 1) < tol:
            return float(s)
        if r < target:
            lo = (s, r)
        else:
            hi = (s, r)
        slope = 1.0
        if prev is not None and prev[0] != s and prev[1] > 0:
            slope = math.log(r / prev[1]) / math.log(s / prev[0])
            slope = min(max(slope, 0.2), 5.0)
        s_new = s * (target / r) ** (1 / slope)
        if (
            lo is not None
            and hi is not None
            and not (min(lo[0], hi[0]) < s_new < max(lo[0], hi[0]))
        ):
            s_new = math.sqrt(lo[0] * hi[0])
        prev = (s, r)
        s = s_new
        r = rms(s)
    raise RuntimeError(f"noise_equivalent_size did not converge for {effect}")


# --------------------------------------------------------------------------------------
# Named scenarios
# --------------------------------------------------------------------------------------
SIX_RUN_DESIGNS = [dict(PROTOTYPE_DESIGN)] * 3 + [dict(NOMINAL_DESIGN)] * 3
SIX_RUN_MASSES = [1.5, 2.3, 3.4, 1.5, 2.3, 3.4]
SIX_RUN_K = [list(K_PROTOTYPE)] * 3 + [list(K_NOMINAL)] * 3
_SIX_RUN = {"runs": 6, "designs": SIX_RUN_DESIGNS, "masses": SIX_RUN_MASSES, "k_true": SIX_RUN_K}
_IDEAL_CAMERA = {"camera_noise": (0.0, 0.0, 0.0), "camera_jitter": 0.0, "camera_drop": 0.0}


def _case(effects=(), **fixed) -> Callable[..., dict]:
    def run(folder, seed: int = 0, **kwargs):
        kw = dict(fixed)
        if "runs" in kwargs and "runs" in fixed:
            # per-run lists of the scenario are cycled to the requested number of runs
            n = int(kwargs["runs"])
            for key in ("designs", "masses", "k_true"):
                if key in kw and not isinstance(kw[key], (Mapping, int, float)):
                    kw[key] = [kw[key][i % len(kw[key])] for i in range(n)]
        kw.update(kwargs)
        return generate(folder, effects, seed=seed, **kw)

    run.__doc__ = f"generate(folder, {effects!r}, seed=seed, **{fixed!r}, **kwargs)"
    run.effects = effects
    run.fixed = dict(fixed)
    return run


CASES: dict[str, Callable[..., dict]] = {
    # clean
    "clean": _case(),
    "noiseless": _case(noise=0.0, **_IDEAL_CAMERA),
    "coloured_noise_only": _case(**_IDEAL_CAMERA),
    "strongly_coloured_noise": _case(noise=0.008, noise_rho=0.8, **_IDEAL_CAMERA),
    "designs_masses_clean": _case(**_SIX_RUN),
    # library effects at their default magnitudes
    "frequency_dependent_loss": _case({"frequency_dependent_loss": {"eta_10": 0.24}}, **_SIX_RUN),
    "cm_offset_coupling": _case({"cm_offset_coupling": {"d_true": -0.085, "d_declared": 0.0}}),
    "bias_load": _case({"bias_load": {"force": 0.076}}),
    "hardening": _case({"hardening": {"h": 1.0}}),
    "friction": _case({"friction": {"F_c": 0.02, "T_c": 0.002}}),
    "channel_gain_mismatch": _case({"channel_gain_mismatch": {"g": 0.03}}),
    # two at once
    "bias_load+cm_offset_coupling": _case(
        {"bias_load": {"force": 0.076}, "cm_offset_coupling": {"d_true": -0.085, "d_declared": 0.0}}
    ),
    # out of library
    "support_mode_near_tilt": _case({"support_mode": {"ratio_to_tilt": 1.15, "zeta": 0.03}}),
    "support_mode_9hz": _case({"support_mode": {"frequency": 9.0, "zeta": 0.03}}),
    "support_mode_23hz": _case({"support_mode": {"frequency": 23.0, "zeta": 0.02}}),
    "support_mode_axial_9hz": _case(
        {"support_mode": {"direction": "z", "frequency_z": 9.0, "zeta": 0.03}}
    ),
    "mains_pickup": _case({"mains_pickup": {"amplitude": 0.01}}),
    "thermal_drift": _case({"thermal_drift": {"amplitude": 0.005, "tau": 2.0}}),
    # campaign shapes: runs, designs, masses, camera, ADC
    "three_run_single_design": _case(runs=3, designs=PROTOTYPE_DESIGN),
    "two_masses": _case(runs=4, masses=[2.3, 3.4, 2.3, 3.4], designs=PROTOTYPE_DESIGN),
    "no_camera": _case(camera=False),
    "no_camera_friction": _case({"friction": {"F_c": 0.02, "T_c": 0.002}}, camera=False),
    "adc_12bit_noisy": _case(adc_bits=12, noise=0.008),
    "cm_declared_off_22mm": _case({"cm_offset_coupling": {"d_true": -0.085, "d_declared": -0.063}}),
    # friction on one DoF or both, and the other friction laws
    "friction_z_only": _case({"friction": {"law": "stribeck", "F_c": 0.02, "T_c": 0.0}}),
    "friction_theta_only": _case({"friction": {"law": "stribeck", "F_c": 0.0, "T_c": 0.002}}),
    "friction_both": _case({"friction": {"law": "stribeck", "F_c": 0.02, "T_c": 0.002}}),
    "friction_lugre": _case({"friction": {"law": "lugre", "F_c": 0.02, "T_c": 0.002}}),
    "friction_dahl": _case({"friction": {"law": "dahl", "F_c": 0.02, "T_c": 0.002}}),
    # one-DoF loads and stiffening
    "bias_torque_only": _case({"bias_load": {"force": 0.0, "torque": 3e-3}}),
    "hardening_z_only": _case({"hardening": {"h_z": 1.0, "h_theta": 0.0}}),
    "hardening_theta_only": _case({"hardening": {"h_z": 0.0, "h_theta": 1.0}}),
    # two effects at once
    "two_effects_bias_friction": _case(
        {"bias_load": {"force": 0.076}, "friction": {"F_c": 0.02, "T_c": 0.002}}
    ),
    "two_effects_gain_hardening": _case(
        {"channel_gain_mismatch": {"g": 0.03}, "hardening": {"h": 1.0}}
    ),
}


def _plain(v):
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (np.floating, np.integer)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None  # e.g. q0 = inf of a linear DoF: strict JSON has no infinity
    return v


def campaign_shapes(cases: Sequence[str] | None = None) -> list[dict]:
    """The campaign shapes spanned by ``CASES`` (no simulation; for a benchmark to iterate).

    Parameters
    ----------
    cases : sequence of str, optional
        Names of ``CASES`` (default all, in their order).

    Returns
    -------
    list of dict
        One per case, JSON-plain: ``name``; ``runs``; ``designs`` (per run) and
        ``n_designs`` (distinct); ``masses`` (per run, kg) and ``n_masses``; ``camera``
        (True: pose columns hold frames; False: all NaN), ``camera_rate`` (Hz, written in
        campaign.yaml in both cases); ``adc_bits`` (None: no quantisation, e.g. noise 0);
        ``noise`` (target std per channel, N) and ``noise_rho``; ``cm_offset``
        (``d_true``, ``d_declared``); ``effects`` (resolved parameters, as in the truth),
        ``effect_names``, ``library_effects``, ``out_of_library_effects``;
        ``friction_law`` (None without friction) and ``friction_dofs``; ``hardening_dofs``;
        ``kwargs`` (the keyword arguments the case passes to ``generate``).  The defaults of
        a call are assumed (``runs`` etc. may be overridden when calling the case).
        Non-finite numbers are written as None (``q0 = inf`` of a linear hardening DoF).
    """
    out = []
    for name in CASES if cases is None else cases:
        case = CASES[name]
        cfg = _config(case.effects, **case.fixed)
        eff = cfg["effects"]
        designs = [{k: float(v) for k, v in d.items()} for d in cfg["designs"]]
        quantised = cfg["adc_bits"] if (cfg["adc_bits"] and max(cfg["noise"]) > 0) else None
        fr = eff.get("friction")
        hd = eff.get("hardening")
        out.append(
            _plain(
                {
                    "name": name,
                    "runs": cfg["runs"],
                    "designs": designs,
                    "n_designs": len({tuple(sorted(d.items())) for d in designs}),
                    "masses": cfg["masses"],
                    "n_masses": len(set(cfg["masses"])),
                    "camera": cfg["camera"],
                    "camera_rate": cfg["camera_rate"],
                    "adc_bits": quantised,
                    "noise": list(cfg["noise"]),
                    "noise_rho": cfg["noise_rho"],
                    "cm_offset": {"d_true": cfg["d_true"], "d_declared": cfg["d_declared"]},
                    "effects": eff,
                    "effect_names": list(eff),
                    "library_effects": [e for e in eff if e in LIBRARY_EFFECTS],
                    "out_of_library_effects": [e for e in eff if e in OUT_OF_LIBRARY_EFFECTS],
                    "friction_law": fr["law"] if fr else None,
                    "friction_dofs": (
                        [a for a, c in (("z", fr["F_c"]), ("theta", fr["T_c"])) if c > 0]
                        if fr
                        else []
                    ),
                    "hardening_dofs": (
                        [a for a in ("z", "theta") if math.isfinite(hd[f"q0_{a}"])] if hd else []
                    ),
                    "kwargs": dict(case.fixed),
                }
            )
        )
    return out
