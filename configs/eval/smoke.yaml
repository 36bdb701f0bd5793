# A small suite for tests and quick looks: 12 drops per level.
levels: [landing_calm, landing, landing_gusty]
controllers:
  - {name: none}
  - {name: heuristic}
  - {name: mpc, kwargs: {replan_s: 10.0}}
drops: 12
seed: 20000
batch_size: 12
