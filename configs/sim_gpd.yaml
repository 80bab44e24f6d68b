# sim_gpd: the rates of gym-pybullet-drones' pid_velocity.py example (physics 240 Hz,
# DSLPIDControl 48 Hz, one policy decision per control step). At 48 Hz the upstream
# attitude loop is bang-bang (see docs/SIM.md); use it to compare with upstream, not to train.
sim:
  physics_hz: 240
  ctrl_hz: 48
  decision_hz: 48
  speed_limit: 0.25
