# A flight-test campaign for system identification: G-12/A-22 drops from 1,500 m AGL around the computed air
# release point, in a sheared, veering wind (6-12 m/s at release altitude, any direction) and light Dryden
# turbulence at 0.3 of the MIL-spec intensity (sigma about 0.6 m/s aloft: calm morning air, when test drops
# are usually flown). Payload mass and temperature are measured on the day, so they are not randomized here.
description: Test campaign - sheared wind, calm-morning turbulence, release around the CARP
release:
  altitude_agl_m: 1500
  at_carp: true
drop_zone:
  elevation_m: 150
  target_m: [0.0, 0.0]
wind:
  type: power_law
  speed_ref_mps: 9
  ref_height_agl_m: 1500
  shear_exponent: 0.25
  direction_ground_deg: 240
  veer_deg: 30
turbulence:
  severity: light
  intensity_scale: 0.3
randomize:
  release_offset_radius_m: [0, 300]
  heading_deg: [0, 360]
  wind_speed_ref_mps: [6, 12]
  wind_direction_ground_deg: [0, 360]
  wind_veer_deg: [0, 40]
