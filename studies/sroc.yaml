# Space Rider Observer Cube (SROC): a 12U CubeSat that docks back to its
# mothership with a probe-drogue interface and this kind of elastomeric joint.
# No SROC mission data is public in the paper; every mission number below is an
# ASSUMPTION, stated as such with its reason. Paper values cite their section.
name: sroc
description: >
  12U chaser latching to a fixed (much heavier) target; size the joint for low
  peak loads while keeping the docked modes clear of the attitude loop and the
  drogue inside its capture envelope.

chaser:
  mass: 20 kg                  # assumption: loaded 12U (CubeSat spec allows up to 24 kg)
  # assumption: uniform 226 x 226 x 340 mm box (12U = 2 x 2 x 3 U), z along the long side
  inertia_cm: [0.278 kg m^2, 0.278 kg m^2, 0.170 kg m^2]
  # assumption: CM at the box centre, 170 mm behind the docking face, joint
  # centre 40 mm ahead of the face (the bench's is ~35 mm, errata item 7)
  cm_offset: [0 mm, 0 mm, -210 mm]

docking:                       # state at latch (the simulation starts at hard docking)
  velocity: [2 mm/s, 0 mm/s, 10 mm/s]   # assumption: GNC-controlled closing, cf. 12 mm/s on the bench (Eq. 18)
  angular_rate: [0, 0.5 deg/s, 0]        # assumption: controlled attitude; the bench's 23 deg/s was uncontrolled
  force: [0, 0, 0]             # assumption: thrusters off at latch (the bench's fans push 76 mN, Sec. 5.1)

model:
  fidelity: rigid-body         # CM is 210 mm behind the joint: lateral/tilt coupling matters (errata item 7)
  dofs: planar
  loss_factor: {eta: 0.15}     # Sec. 3: neoprene at 1 Hz, room temperature

design:
  baseline: nominal            # Table 1 nominal design, the reference of the objective
  bounds: {}                   # Table 1 ranges (Sec. 4.1)

objective:
  mode: weighted               # peak F_z / v_i and T_y / v_i (Eq. 21), each over the baseline's value
  weights: {F_z: 1.0, T_y: 1.0}
  contact:                     # Table 3's loads at contact (F^_zi, T^_yi) join the post-latch ones
    # assumption: weight 0.5, contact and post-latch loads count equally -- the paper
    # motivates the joint by both (Sec. 1: impulsive first-contact loads cause rebounds;
    # Sec. 4: post-latch peaks) and gives no ranking. Each term = 0.5 post-latch / baseline
    # + 0.5 mean initial peak / baseline over the approach budget's corners (+a, +b), (+a, -b)
    weight: 0.5
    # assumption: rtol 1e-7 of the contact integrator, so that the polish's forward
    # differences (step 1e-6 of each range) see the design's effect, not integration noise
    rtol: 1.0e-7
    # assumption: 2 s of contact phase at most; the initial peak ends at the second
    # contact episode, reached well within it at the budget corners
    t_max: 2 s

constraints:
  frequency:
    min: 0.30 Hz               # assumption: 12U attitude loop bandwidth ~0.03 Hz; keep a decade of separation
    max: 10 Hz                 # Sec. 3: constant loss factor valid for the first two modes below ~10 Hz
    max_modes: 2
  misalignment:
    mode: computed             # tolerance from the contact phase (model.misalignment_tolerance) >= budget
    approach_lateral: 10 mm    # assumption: GNC lateral accuracy at contact
    approach_angular: 2 deg    # assumption: GNC attitude accuracy at contact
    capture_lateral: 20 mm     # Sec. 5.1: probe-drogue tolerates > +-20 mm (mode: static only)
    capture_angular: 5 deg     # Sec. 5.1: and +-5 deg (mode: static only)
    # resolution: 3 points per edge (corners + edge mid-points) and 7 bisection steps on
    # [0, 3] x budget: scale step 3/128 = 0.023, i.e. 0.23 mm and 0.05 deg -- fine against
    # the margins measured over Table 1 (tolerance 0.6-2.7 x the budget); ~1 s a design
    points_per_edge: 3
    iterations: 7
    scale_max: 3.0
  capture:
    min_probability: 0.99      # assumption: a missed capture costs a re-approach; 1 in 100 accepted
    samples: 1000              # Wilson 95 % half-width ~0.6 % at P = 0.99; ~1-2 s a design here
    seed: 13
    # assumption: the robust search's P(capture) >= 0.99 constraint counts the first 250 of
    # the 1000 approaches (at most 2 misses), 4x cheaper a design; the robust optimum's
    # P(capture) is then counted on all 1000 (the capture step's figure)
    search_samples: 250
  axial_stroke: 2 mm           # assumption: free axial travel of the drogue before hard stops
  annulus_min_width: 5 mm      # assumption: narrowest ring that can be cut and clamped reliably

interface:                     # probe-drogue: no SROC drogue is public; every number an ASSUMPTION
  tip_radius: 5 mm             # assumption: the bench probe (Interface.bench) scaled 1:1, a 10 mm tip
  probe_length: 30 mm          # assumption: as the bench probe; the 12U face leaves room for it
  mouth_radius: 30 mm          # assumption: as the bench: clears the 10 mm budget + 5 mm tip with margin
  half_angle: 50 deg           # assumption: steep enough to slide in for mu < 1/tan(50 deg) = 0.84
  receptacle_radius: 6.5 mm    # assumption: 1.5 mm radial clearance on the tip, as the bench
  receptacle_depth: 12 mm      # assumption: as the bench
  mouth_z: -30 mm              # assumption: mouth plane 30 mm ahead of CJ, as the bench
  contact_stiffness: 5.0e7     # assumption (N/m^1.5): polymer tip on a printed wall (Hertz, E* ~ 0.5 GPa)
  contact_exponent: 1.5        # Hertz: sphere on a surface
  restitution: 0.5             # assumption: polymer pair at cm/s
  friction: 0.2                # assumption: polymer on polymer, dry
  drogue_mass: 0.12 kg         # assumption: printed cone with an aluminium ring, as the bench
  drogue_inertia: 1.2e-4 kg m^2  # assumption: as the bench, about CJ
  thrust: 0.1 N                # assumption: 12U cold-gas thrusters (10-100 mN class) pushing during contact

search:
  trials: 200                  # Optuna trials (TPE), in batches
  batch: 8
  seed: 20261213
  sampler: tpe
  polish: true                 # SLSQP from the best feasible trial
  check_samples: 1000000       # optimality check: Sobol-sequence designs through the vectorised model

uncertainty:
  inputs:                      # all ASSUMPTIONS unless a paper section is cited
    mass: {dist: normal, std: 1.0 kg}                   # +-5 % (1 sigma) on the 20 kg estimate
    inertia_x: {dist: uniform, low: 0.85, high: 1.15}   # +-15 % on each principal moment
    inertia_y: {dist: uniform, low: 0.85, high: 1.15}
    inertia_z: {dist: uniform, low: 0.85, high: 1.15}
    cm_x: {dist: normal, std: 5 mm}                     # CM position knowledge, 5 mm (1 sigma) per axis
    cm_y: {dist: normal, std: 5 mm}
    cm_z: {dist: normal, std: 10 mm}
    loss_factor: {dist: uniform, low: 0.12, high: 0.24} # Sec. 3: 0.15 at 1 Hz, 0.24 at 10 Hz
    k_x: {dist: lognormal, sigma: 0.08}                 # estimator error: prototype k_x +8 % (Eq. 19 vs chi)
    k_z: {dist: lognormal, sigma: 0.08}                 # assumption: same spread on the other fits
    k_theta: {dist: lognormal, sigma: 0.08}
    velocity_z: {dist: truncnorm, std: 3 mm/s, low: 2 mm/s, high: 20 mm/s}  # closing-speed dispersion
  approach:                    # GNC dispersion at first contact (P(capture)); all ASSUMPTIONS
    lateral: {dist: normal, std: 3.33 mm}      # the 10 mm budget as 3 sigma
    tilt: {dist: normal, std: 0.667 deg}       # the 2 deg budget as 3 sigma
    lateral_velocity: {dist: normal, std: 0.67 mm/s}  # the 2 mm/s docking lateral speed as 3 sigma
    axial_velocity: {dist: truncnorm, mean: 10 mm/s, std: 3 mm/s, low: 2 mm/s, high: 20 mm/s}  # as velocity_z
    tilt_rate: {dist: normal, std: 0.167 deg/s}  # the 0.5 deg/s docking rate as 3 sigma
  sensitivity:
    base_samples: 2048         # power of two; indices are also computed at 2N for the convergence check
    bootstrap: 100
    confidence: 0.95
    convergence_tol: 0.05
    design_space: true         # global version of the paper's one-at-a-time appendix study
    seed: 11
  robustness:
    samples: 100000            # Monte Carlo, common random numbers for every design
    seed: 12
    # the capture constraints under the inputs on the first 128 samples (8 contact cases
    # each, ~1.3 s a design): with no violation the Wilson 95 % bound is 2.9 %, below the
    # robust optimum's 5 % violation limit
    capture_samples: 128
  robust:
    enabled: true
    quantile: 0.95             # minimise the P95 objective
    max_violation_probability: 0.05
    samples: 256
    trials: 96
    check_samples: 1024
  backend:
    name: sequential           # fastest on one 2-core machine (numba threads); loky, dask (LocalCluster or scheduler: tcp://...) to scale out
    workers: 2
    chunk: 32768
