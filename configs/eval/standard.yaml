# The standard landing benchmark: every controller on the same frozen drops of every level.
# Drop k of a level uses seed 10000 + k.
levels: [landing_calm, landing, landing_gusty]
controllers:
  - {name: none}
  - {name: random}
  - {name: pointing}
  - {name: heuristic}
  - {name: mpc}
  - {name: mpc_gust}  # the MPC on the wind estimator's mean profile with its gust state (agents/mpc.py)
  - {name: sb3}    # the shipped PPO policy (chute_env/policies/landing), checksum-verified
  - {name: sb3, label: sb3_wind, kwargs: {policy: landing_wind}}  # PPO trained on Landing-v1 (wind estimate)
  - {name: handover}  # sb3_wind above 150 m above the ground, the MPC below (chute_env.agents.handover)
drops: 200
seed: 10000
batch_size: 200
