# sim/: quadrotor dynamics, controller, maps, collision, sensing, reward, multi-drone env.
