# The paper's proposed learner as the paper states its tie-break: δ = 1, one step's cost, so the
# rule only separates near-identical Q-values. Which shared values let it learn at that δ?
#   uavnav sweep configs/sweep-proposed-delta1.yaml --out runs/sweep-delta1
# Results of the run on record: docs/sweep-proposed-delta1.md.
variants: [proposed]
seeds: [0, 1, 2, 3, 4]
maps: [paper, detour]
grid:
  learner.learning_rate: [1.0e-4, 3.0e-4]
  learner.target_update: [250, 1000]
  learner.l2: [0.0, 1.0e-4]
episodes: 2000
set:
  - learner.tiebreak_delta=1.0
