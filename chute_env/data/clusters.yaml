# Multi-canopy systems for chute_env.cluster (SI). Orion's from Table 5 and Table 1 of the Orion two-parachute
# modal analysis; the G-12 clusters from the airdrop catalogue (Table V of Heinrich et al. 1973) on a platform
# load scaled to the canopy count. Values marked "chosen" are not in the sources (docs/clusters.md).

orion2:
  description: Orion CPAS, two mains on the capsule (Table 5; Table 1's free-stream aerodynamics)
  canopies: 2
  canopy:
    reference_area_m2: 981.33          # S_ref 10,563 ft^2 per canopy
    dry_mass_kg: 148.32                # W_C 327 lb
    total_mass_kg: 4480.3              # m_C 307 slug, dry and entrapped air
    riser_length_m: 71.63              # L 235 ft, capsule to canopy
    aero: {model: orion, ca0: 0.777, ca_alpha: 0.0, alpha0_rad: 0.23, cn_alpha_per_rad: 0.4, cn_alphadot_s: 1.5}
    # ca0 chosen: Fig. 9's nominal 34 ft/s descent at sea level; ca_alpha not given (0)
  payload_mass_kg: 9936.4              # W_L 21,906 lb
  payload_cds_m2: 0.0                  # Eq. 25: the capsule's drag is ignored
  proximity: {cn_prox: 0.05, distance_m: 22.9}  # chosen: the flights' 0.26 rad flyout (Sec. IV); d_prox the inflated diameter

g12x2:
  description: two G-12 canopies on a 4,400 lb platform (Table V canopies, the 8 x 8 ft platform's drag)
  canopies: 2
  canopy:
    reference_area_m2: 298.87          # S0 = pi/4 64^2 ft^2
    dry_mass_kg: 49.67                 # 109.5 lb canopy with lines (Table V W_p)
    total_mass_kg: 1297.6              # dry, the included air rho V (489.9 m^3) and the apparent rho pi D_p^3/12 at sea level
    riser_length_m: 17.44              # station s5: skirt to load 57.21 ft
    aero: {model: drag, cd0: 0.75}
  payload_mass_kg: 1995.8              # 2 x 2,200 lb
  payload_cds_m2: 7.135                # (C_D S)_A 76.8 ft^2
  proximity: {cn_prox: 0.05, distance_m: 12.6}  # Orion's coefficient; d_prox the inflated diameter

g12x3:
  description: three G-12 canopies on a 6,600 lb platform
  canopies: 3
  canopy:
    reference_area_m2: 298.87
    dry_mass_kg: 49.67
    total_mass_kg: 1297.6
    riser_length_m: 17.44
    aero: {model: drag, cd0: 0.75}
  payload_mass_kg: 2993.7
  payload_cds_m2: 7.135
  proximity: {cn_prox: 0.05, distance_m: 12.6}  # Orion's coefficient; d_prox the inflated diameter
