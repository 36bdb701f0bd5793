# The default drop: a G-12/A-22 released 1,500 m above a drop zone 150 m above MSL, at the computed air release
# point (planned with the true mean wind) plus a 300 m offset, in a sheared and veering wind: about 2.9 m/s from
# 240 deg at 10 m, 10 m/s from 280 deg at 1,500 m (power law, exponent 0.25), with light Dryden turbulence.
description: Default drop - 1500 m AGL over a 150 m MSL drop zone, sheared and veering wind, light turbulence
release:
  altitude_agl_m: 1500
  at_carp: true
  offset_m: [300.0, 0.0]
  heading_deg: 0
drop_zone:
  elevation_m: 150
  target_m: [0.0, 0.0]
atmosphere:
  model: isa
  temperature_offset_k: 0
wind:
  type: power_law
  speed_ref_mps: 10.0
  ref_height_agl_m: 1500
  shear_exponent: 0.25
  direction_ground_deg: 240
  veer_deg: 40
turbulence:
  severity: light
sim:
  physics_dt_s: 0.05
  decision_dt_s: 1.0
  log_rate_hz: 10
  max_time_s: 1200
