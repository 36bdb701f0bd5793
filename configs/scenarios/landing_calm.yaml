# LandingCalm-v0: no wind, no turbulence. Each episode draws the release altitude (1,200-1,800 m AGL), an offset
# of up to 400 m from the target at a random bearing, the heading, the payload mass (700-1,100 kg), a temperature
# offset (+/-15 K) and the drop-zone elevation (0-1,500 m MSL).
description: LandingCalm - no wind; randomized release, payload, air and drop zone
release:
  altitude_agl_m: 1500
  at_carp: true
wind:
  type: uniform
  uniform_mps: [0.0, 0.0]
turbulence:
  severity: none
randomize:
  release_altitude_agl_m: [1200, 1800]
  release_offset_radius_m: [0, 400]
  heading_deg: [0, 360]
  payload_mass_kg: [700, 1100]
  temperature_offset_k: [-15, 15]
  drop_zone_elevation_m: [0, 1500]
episode:
  success_radius_m: 50
  time_limit_s: 900
