# LandingGusty-v0: stronger wind (8-16 m/s aloft), moderate Dryden turbulence, a forecast with a 2 m/s bias and a
# 1.5 m/s altitude-correlated error, and up to two thermal/downdraft columns (radius 150-400 m, -2..+3 m/s)
# within 1.5 km of the target.
description: LandingGusty - moderate turbulence, larger forecast error, thermals
release:
  altitude_agl_m: 1500
  at_carp: true
wind:
  type: power_law
  speed_ref_mps: 12
  ref_height_agl_m: 1500
  shear_exponent: 0.25
  direction_ground_deg: 240
  veer_deg: 40
turbulence:
  severity: moderate
forecast:
  bias_std_mps: 2.0
  random_std_mps: 1.5
  correlation_m: 400
thermals:
  count: [0, 2]
  radius_m: [150, 400]
  peak_mps: [-2.0, 3.0]
  placement_radius_m: 1500
randomize:
  release_altitude_agl_m: [1200, 1800]
  release_offset_radius_m: [0, 500]
  heading_deg: [0, 360]
  payload_mass_kg: [700, 1100]
  wind_speed_ref_mps: [8, 16]
  wind_direction_ground_deg: [0, 360]
  wind_veer_deg: [0, 60]
  wind_shear_exponent: [0.15, 0.35]
  temperature_offset_k: [-15, 15]
  drop_zone_elevation_m: [0, 1500]
episode:
  success_radius_m: 50
  time_limit_s: 900
