# Aircraft: Landing-v0's weather, but the drop starts at the C-130's ramp at 130 kt (the G-12D deployed by its
# static-line pilot chute) released at the computed air release point of the whole drop for the forecast, its
# forward throw and height loss included. The opening (separation, deployment, snatch, inflation) is flown in the
# true wind before the first decision: the risers have no authority until full open, and the episode's first
# observation is the full-open state (chute_env.airdrop, docs/airdrop.md).
description: Aircraft - Landing-v0 released from the aircraft ramp at 130 kt; the episode begins at full open
release:
  phase: aircraft
  airspeed_kt: 130
  deployment: pilot-chute
  altitude_agl_m: 1500
  at_carp: true
wind:
  type: power_law
  speed_ref_mps: 10
  ref_height_agl_m: 1500
  shear_exponent: 0.25
  direction_ground_deg: 240
  veer_deg: 40
turbulence:
  severity: light
forecast:
  bias_std_mps: 1.0
  random_std_mps: 1.0
  correlation_m: 500
randomize:
  release_altitude_agl_m: [1200, 1800]
  release_offset_radius_m: [0, 400]
  heading_deg: [0, 360]
  payload_mass_kg: [700, 990]
  wind_speed_ref_mps: [6, 14]
  wind_direction_ground_deg: [0, 360]
  wind_veer_deg: [0, 60]
  wind_shear_exponent: [0.15, 0.35]
  temperature_offset_k: [-15, 15]
  drop_zone_elevation_m: [0, 1500]
episode:
  success_radius_m: 50
  time_limit_s: 900
