# The source paper's device and drive on the lumped two-body plant (the paper's
# semi-analytical model). Equations and symbols: docs/model.md. SI units.
description: >
  PZT-5A shear plate 5 x 5 x 0.75 mm between Cu-Be electrodes, two 2 mm steel balls as the
  slider, exponential drive of 300 V (12 ms rise, 4 us drop, 3 ms delay), LuGre friction.

slider:
  # Two AISI 52100 balls of 2 mm diameter (the paper gives no size): 2 * (4/3) pi (1 mm)^3
  # * 7810 kg/m^3 = 6.54e-5 kg, no extra load.
  mass: 6.54e-5
  preload: 0.0

actuator:
  model: lumped
  # One-mode reduction of the same FEM stack that config/plant_fem.yaml reduces (paper
  # mesh; `inertial-slider fem` prints these): its dominant x-shear mode, 333.5 kHz,
  # normalised at the ball contacts: m_a = 1 / phi^2 ...
  mass: 2.8355e-4
  # ... and k_a = omega^2 / phi^2. (The analytic anchors, a third of the plate plus the
  # top electrode, 1.1031e-4 kg, and the pure shear stiffness c55 A / t = 7.0177e8 N/m,
  # give a 401 kHz plate; the FEM's electrodes and bonds lower it.)
  stiffness: 1.2449e9
  # Mechanical Q of about 25 for the bonded stack (the ceramic alone has Qm = 75 on the
  # PZT-5A data sheet; the silver-epoxy and cyanoacrylate bonds dissipate more).
  damping_ratio: 0.02
  # Free stroke of one shear plate: d15 = 584 pm/V.
  stroke_per_volt: 5.84e-10
  # Plate rating used to refuse absurd commands (600 V/mm across 0.75 mm).
  max_voltage: 450.0

friction:
  model: lugre
  # Dry steel on copper alloy, handbook values (static 0.53, kinetic 0.36 for copper on
  # mild steel, as tabulated e.g. in Marks' Standard Handbook for Mechanical Engineers).
  mu_static: 0.53
  mu_kinetic: 0.36
  # Mid-range of the Stribeck velocities surveyed by Armstrong-Helouvry et al. (1994)
  # for lubricant-free metal contacts (1e-4 .. 1e-2 m/s); Gaussian shape (exponent 2).
  stribeck_velocity: 1.0e-3
  stribeck_exponent: 2
  viscous: 0.0
  stick_velocity: 1.0e-6
  # Bristle stiffness = Mindlin's initial tangential stiffness of the two Hertzian
  # contacts, 8 a G* per ball: a = 1.40 um (load m_s g / 2 per ball, R = 1 mm,
  # E* = 87 GPa steel on Cu-Be), G* = 18 GPa -> 2.0e5 N/m per ball, 4.0e5 N/m for two.
  sigma0: 4.0e5
  # Micro-damping sqrt(sigma0 m_s) (damping ratio 0.5 of the bristle with the slider),
  # the choice of Canudas de Wit et al. (1995).
  sigma1: 5.1

waveform:
  shape: exponential
  amplitude: 300.0
  rise_time: 12.0e-3
  drop_time: 4.0e-6
  delay_time: 3.0e-3
  direction: 1
