# The paper's own bench (Sec. 5.1): 2U mock-up on air bearings docking to a
# fixed drogue through the joint; Eq. 18 conditions at latch. Used to check the
# optimiser on the paper's case.
name: lab
description: Air-bearing bench of the paper with the Eq. 18 latch conditions.

chaser:
  mass: 2.3 kg                 # Sec. 5.1: vehicle mass
  # Sec. 5.1: 10 x 10 x 20 cm box, 20 cm vertical (y); uniform density (assumption)
  inertia_cm: [0.009583 kg m^2, 0.003833 kg m^2, 0.009583 kg m^2]
  cm_offset: [0 mm, 0 mm, -85 mm]   # errata item 7: from k_theta = 12.88 N m/rad at f_theta = 4.00 Hz (Table 3)

docking:
  velocity: [5 mm/s, 0 mm/s, 12 mm/s]   # Eq. 18
  angular_rate: [0, 23 deg/s, 0]        # Eq. 18
  force: [0, 0, 0]             # fan thrust (76 mN, Sec. 5.1) left out, as in the paper's simulations

model:
  fidelity: rigid-body
  dofs: planar
  loss_factor: {eta: 0.15}     # Sec. 3

design:
  baseline: nominal
  bounds: {}

objective:
  mode: weighted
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
    min: 1.0 Hz                # assumption: a decade above a 0.1 Hz attitude loop
    max: 10 Hz                 # Sec. 3
    max_modes: 2
  misalignment:
    approach_lateral: 10.2 mm  # Fig. 10b: rough docking, misalignment at first contact
    approach_angular: 4.1 deg  # Fig. 10b (the smooth case, Fig. 10a, had 5.2 mm and 2.7 deg)
    capture_lateral: 20 mm     # Sec. 5.1 (mode: static only)
    capture_angular: 5 deg     # Sec. 5.1 (mode: static only)
    mode: computed             # tolerance of the contact phase >= the Fig. 10b budget
  axial_stroke: 3 mm           # assumption
  annulus_min_width: 5 mm      # assumption

interface:                     # Interface.bench(): every number an ASSUMPTION (see its docstring)
  tip_radius: 5 mm
  probe_length: 30 mm
  mouth_radius: 30 mm
  half_angle: 50 deg
  receptacle_radius: 6.5 mm
  receptacle_depth: 12 mm
  mouth_z: -30 mm
  contact_stiffness: 5.0e7     # N/m^1.5
  contact_exponent: 1.5
  restitution: 0.5
  friction: 0.2
  drogue_mass: 0.12 kg
  drogue_inertia: 1.2e-4 kg m^2
  thrust: 0.076 N              # Sec. 5.1: the fans push 76 mN during the approach

search:
  trials: 240
  batch: 8
  seed: 7
  sampler: tpe
  polish: true
  check_samples: 1000000
