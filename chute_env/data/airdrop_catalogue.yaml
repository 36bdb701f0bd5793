# Canopies, deployment aids and loads of Heinrich, Noreen & Saari (1973), Tables III-VII and Figs 28-32.
#
# Transcribed in the report's units (ft, lb, ft^2, ft^3, lb/ft; the unit is in each key's name) so that every
# number can be checked against the table it came from; chute_env.airdrop.catalogue converts to SI once, on load.
# Values marked "chosen" are not in the report (see docs/airdrop.md, "What the report does not give").

canopies:
  t10:
    description: T-10 personnel parachute, 35 ft extended-skirt (10 % flat extension) nylon canopy (Table III)
    table: III
    shape: extended_skirt
    d0_ft: 35.0
    cd0: 0.70
    projected_diameter_ratio: 0.686   # D_pmax / D0, Eq. 164 (C_D on projected area 0.70 / 0.686^2 = 1.487)
    volume_ft3: 3317.5
    canopy_weight_lb: 11.7
    line_count: 30
    line_length_ft: 25.0
    lines_weight_lb: 2.42
    riser_length_ft: 2.5
    risers_weight_lb: 1.0
    skirt_to_load_ft: 27.8            # station s5
    porosity_cfm: [71.0, 132.0]       # ft^3/ft^2/min at 1/2 in of water (MIL-C-7020 Type I)
    bag: {cds_ft2: 0.33, weight_lb: 3.3}
    load_weight_lb: [150.0, 360.0]    # chosen: personnel with equipment
    default_load: jumper
    descent: point_mass
    deployments:
      static-line: {static_line_ft: 15.0}
  g13:
    description: G-13 cargo parachute, 32 ft hemispherical cotton canopy (Table IV); flat-circular geometry constants
    table: IV
    shape: flat_circular
    d0_ft: 32.0
    cd0: 0.75
    projected_diameter_ratio: 0.648
    volume_ft3: 2185.62
    canopy_weight_lb: 23.69
    line_count: 20
    line_length_ft: 30.0
    lines_weight_lb: 4.8
    riser_length_ft: 2.5
    risers_weight_lb: 1.2
    skirt_to_load_ft: 31.635          # station s5
    porosity_cfm: [153.0, 233.0]      # cotton muslin 4.25 oz/yd^2 (OCR "1S3-233")
    bag: {cds_ft2: 0.33, weight_lb: 10.0}   # chosen: the report gives W_p - W_c = 10 lb for the pack
    load_weight_lb: [200.0, 500.0]
    default_load: a21
    descent: point_mass
    deployments:
      static-line: {static_line_ft: 15.0}
  g12d:
    description: G-12D cargo parachute, 64 ft solid flat circular nylon canopy (Tables V and VI)
    table: V, VI
    shape: flat_circular
    d0_ft: 64.0
    cd0: 0.75
    projected_diameter_ratio: 0.648   # Eq. 162 (C_D on projected area 0.75 / 0.648^2 = 1.786)
    volume_ft3: 17301.5
    canopy_weight_lb: 76.79
    line_count: 64
    line_length_ft: 51.0
    lines_weight_lb: 27.9
    riser_length_ft: 5.42
    risers_weight_lb: 4.75
    skirt_to_load_ft: 57.21           # station s5 (pilot-chute rigging)
    porosity_cfm: [90.0, 165.0]       # MIL-C-7350 Type I, 2.25 oz/yd^2
    spring_constant_lb_per_ft: 4777.0 # 1/A of lines, risers, extensions and bridle
    bag: {cds_ft2: 1.78, weight_lb: 6.0}
    load_weight_lb: [500.0, 2200.0]
    default_load: a22
    descent: g12
    deployments:
      pilot-chute: {static_line_ft: 15.0, aid: g12_pilot_chute}
      extraction: {aid: ringslot_15ft_reefed_12ft, bridle_ft: 8.0, skirt_to_load_ft: 62.5, load: platform_8x8}
  g11a:
    description: G-11A cargo parachute, 100 ft solid flat circular nylon canopy (Table VII)
    table: VII
    shape: flat_circular
    d0_ft: 100.0
    cd0: 0.75
    projected_diameter_ratio: 0.648
    volume_ft3: 66700.0
    canopy_weight_lb: 133.7
    line_count: 120
    line_length_ft: 35.0
    lines_weight_lb: 20.7
    riser_length_ft: 60.0
    risers_weight_lb: 37.6            # 12 risers 33.6 lb and the 20 ft load attachment riser 4 lb
    skirt_to_load_ft: 119.3           # station s5
    porosity_cfm: [70.0, 176.0]       # MIL-C-7020 Type II, 1.6 oz/yd^2
    spring_constant_lb_per_ft: 910.7
    bag: {cds_ft2: 2.33, weight_lb: 28.0}
    load_weight_lb: [2000.0, 5000.0]  # the report's runs: 3500 and 5000 lb
    default_load: platform_8x8
    descent: point_mass
    deployments:
      extraction: {aid: ringslot_15ft_reefed_12ft}
      reefed-main: {reefing_line_ft: 20.0, cut_after_release_s: 4.0}

aids:
  g12_pilot_chute:
    description: static-line-deployed octagonal pilot chute of the G-12D (Table V); (C_D S)_II 26.016 ft^2 with the bag
    cds_ft2: 24.236                   # (C_D S)_II 26.016 less the bag's 1.78 (the table's D0 of 5.66 ft gives less)
    weight_lb: 4.25                   # canopy 1.75, line and bridle 2.0, pack 0.5
    suspension_ft: 14.75              # (L_s + L_Br) of the pilot chute
    d0_ft: 5.66
  ringslot_15ft_reefed_12ft:
    description: 15 ft ringslot extraction parachute reefed to an effective 12 ft (260 in reefing line), C_D0 0.55
    cds_ft2: 62.2                     # 0.55 pi/4 12^2
    weight_lb: 18.06                  # 8.06 lb chute and the 10 lb extraction bridle (60 ft)

loads:
  jumper: {description: paratrooper with equipment (Table III), weight_lb: 250.0, cds_ft2: 6.0}
  a21: {description: A-21 container 30 x 30 x 20 in (Table IV), weight_lb: 500.0, cds_ft2: 7.125}
  a22: {description: A-22 container (Table V), weight_lb: 2200.0, cds_ft2: 18.9}
  platform_8x8: {description: 8 x 8 ft airdrop platform (Tables VI and VII), weight_lb: 2200.0, cds_ft2: 76.8}

envelope:
  airspeed_kt: [90.0, 160.0]          # the report's runs (100 and 130 kt) and the C-130's airdrop speeds
  in_aircraft_travel_ft: 40.0         # chosen: platform travel to the ramp sill under the extraction force (Eq. 11)
