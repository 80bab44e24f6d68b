# quick: small arena, few drones, the `quick` model; trains in about 10 minutes on 2 cores.
seed: 1
model:
  preset: quick
sim:
  physics_hz: 240
  ctrl_hz: 240
  decision_hz: 48
  drones: 4
  arena:
    size: [10.0, 10.0, 3.0]
  episode:
    max_seconds: 40.0
