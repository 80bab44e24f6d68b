# sim_paper: a larger arena for paper-scale runs (8 drones, 20 x 20 x 5 m). The maps keep
# their names (I-10 ... III-50-test); only the arena and the grid grow.
sim:
  drones: 8
  arena:
    size: [20.0, 20.0, 5.0]
  episode:
    max_seconds: 120.0
