# G-12 canopy on an A-22 container with four PMA risers.
# Dobrokhodov, Yakimenko & Junge (2003), Appendix: Tables A1 (dimensions) and A2 (masses).
# Everything else (centroids, z_G, inertias, apparent masses) is computed from these.
geometry:
  suspension_line_length_m: 15.55      # l_SL, Table A1
  pma_length_pressurized_m: 5.80       # l_PMA = l_min, Table A1
  pma_length_vented_m: 7.62            # l*_PMA = l_max, Table A1
  canopy_radius_uninflated_m: 9.75     # R_0, Table A1
  inflated_radius_ratio: 0.6666666666666666  # R_p / R_0 = 2/3, Table A1
  canopy_shape_ratio: 0.82             # epsilon, Table A1
  payload_size_m: 1.22                 # a_pl, cubic container edge, Table A1
masses:
  canopy_kg: 22.8                      # m_1, Table A2
  suspension_lines_kg: 35.3            # m_2, Table A2
  pmas_kg: 13.4                        # m_3, Table A2
  payload_kg: 990.0                    # m_4, Table A2
