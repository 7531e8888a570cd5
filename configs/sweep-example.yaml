# uavnav sweep configs/sweep-example.yaml --out runs/sweep
# Every (variant, map, grid point) cell trains all seeds in one vmapped run.
variants: [dqn-er, proposed]
seeds: [0, 1, 2]
maps: [paper]
grid:
  learner.learning_rate: [1.0e-4, 3.0e-4]
  learner.tiebreak_delta: [5.0, 20.0]
episodes: 300
set:
  - learner.buffer_size=4096
