# Landing-v0: a sheared, veering power-law wind (6-14 m/s at 1,500 m AGL from any direction, veer 0-60 deg,
# exponent 0.15-0.35), light Dryden turbulence, and a forecast with a 1 m/s bias and a 1 m/s altitude-correlated
# error. Released around the computed air release point for the FORECAST wind, up to 400 m off.
description: Landing - sheared mean wind, light turbulence, forecast error
release:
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
  payload_mass_kg: [700, 1100]
  wind_speed_ref_mps: [6, 14]
  wind_direction_ground_deg: [0, 360]
  wind_veer_deg: [0, 60]
  wind_shear_exponent: [0.15, 0.35]
  temperature_offset_k: [-15, 15]
  drop_zone_elevation_m: [0, 1500]
episode:
  success_radius_m: 50
  time_limit_s: 900
