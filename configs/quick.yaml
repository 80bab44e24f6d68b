# quick: small arena, 4 drones per map, the `quick` model (width 64, 2 + 2 layers), co-trained on the 9
# training maps; meant to train in about 10 minutes on 2 cores. The drone flies at up to 1 m/s and
# decides at 6 Hz (the controller still runs at 240 Hz), so a 6 m crossing is ~36 decisions.
# Choices that differ from the paper's table, each measured on this setting (docs/TRAINING.md):
# - 6 Hz decisions (paper: 48 Hz at 0.25 m/s): at 12 Hz the same budget learned next to nothing; each
#   decision moves the drone further, so progress and collisions are credited to fewer actions.
# - gamma 0.96 per 6 Hz step = 0.78 per second, the paper's 0.99 per 48 Hz step is 0.62 per second; 0.99 at
#   6 Hz would look 2.5x further ahead in time than the paper does.
# - random start/goal pairs from each map's slots every episode: with fixed pairs the policy learns the 36
#   routes of the training maps, not to fly to a goal.
# - 12 minibatches (3 drones' episodes each) instead of 4: 24 Adam steps per update (2 epochs) instead of 8.
# - per_axis actions (velocity = 1 m/s x a[0:3], capped), not VelocityAviary's direction + |a3| speed: on
#   the empty map the same budget reached 100% training success instead of 47%; on the unseen 10% maps
#   DTPPO reaches 1 m of the goal in 81-94% of flights after 250 updates, against 44-69% after 300
#   updates with VelocityAviary (docs/TRAINING.md).
# - 2 epochs per update (the paper's table gives none; CleanRL uses 10, we used 4): the learner is ~85% of
#   an update, so an update costs about two thirds (2,545 against 1,710 env steps/s); on this setting
#   2 epochs also took off in fewer updates (training success 56% at update 220 against 4 epochs' 53% at
#   300).
# - 400 updates (1.73M env steps, ~11 minutes on 2 idle cores), the learning rate held at 5e-4 for the
#   first 60% (ppo.anneal_from) and annealed linearly to 0 after: annealing from the first update had
#   DTPPO's success take off ~100 updates later, a constant rate to the end left the last policies
#   oscillating (docs/TRAINING.md).
# - obstacle avoidance (docs/TRAINING.md, "Obstacle avoidance"): the range shield on (sim.shield.*,
#   docs/SIM.md: onboard collision prevention between the action and the velocity controller, from the
#   drone's own range scan and neighbours; the blob carries it and the firmware flies it) with face lines
#   (sim.shield.face_tolerance: a ray hitting a flat face is held off the face, not a wall square to the
#   ray, so flying along a wall is not braked) and circles (sim.shield.circle_tolerance: a ray hitting a
#   vertical cylinder is held off the cylinder's nearest point, so flying round it is not braked either),
#   the ring's rays tilted 15 degrees alternately up and down
#   (sim.sensing.ray_tilt, so the shield and the policy see the edges of Scene III's shapes just above and
#   below), crash semantics in training (a contact ends that drone's flight, as in `dtppo eval --crash`),
#   and imitation of the privileged planner's goal field for the whole run (ppo.teacher_field,
#   DAgger-style: the policy flies, the teacher labels each visited state with the direction of the
#   cheapest route from there, docs/PLANNER.md; braking and other drones are the shield's), with little
#   exploration noise (log-std -2) and a unit-gain actor head so the imitation fits in the budget.
#   Measured at 400 updates, seed 1, 64 flights per unseen map with crash semantics: collision-free
#   success 1.00 / 1.00 / 1.00 on the 10% maps, 0.91 / 1.00 / 0.94 on the 50% maps (I, II, III;
#   docs/RESULTS.md). The paper's setting is configs/paper.yaml.
seed: 1
threads: 2
run:
  dir: runs/quick
model:
  preset: quick
sim:
  physics_hz: 240
  ctrl_hz: 240
  decision_hz: 6
  speed_limit: 1.0
  action_mapping: per_axis
  drones: 4
  arena:
    size: [10.0, 10.0, 3.0]
  episode:
    max_seconds: 20.0
    random_starts: true
  collision:
    response: terminate
  sensing:
    ray_tilt: 15.0
  shield:
    enabled: true
    face_tolerance: 0.001
    circle_tolerance: 0.001
train:
  updates: 400
  checkpoint_every: 5
ppo:
  gamma: 0.96
  epochs: 2
  minibatches: 12
  anneal_from: 0.6
  imitation_coef: 5.0
  imitation_until: 1.0
  teacher_field: true
  init_log_std: -2.0
  policy_head_gain: 1.0
