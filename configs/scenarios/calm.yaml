# No wind, no turbulence: the same drop zone and release altitude as default, released 300 m east of the target.
description: Calm air - no wind, no turbulence, release 300 m east of the target at 1500 m AGL
release:
  altitude_agl_m: 1500
  at_carp: false
  offset_m: [300.0, 0.0]
drop_zone:
  elevation_m: 150
wind:
  type: uniform
  uniform_mps: [0.0, 0.0]
turbulence:
  severity: none
