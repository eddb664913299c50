# The neuroevolution study, Table 1: the simple GA (Such et al.) on the neuroevolution study's CNN, Eq. 1.
#   drivelab train ga --config configs/seed001_ga.yaml --out runs/seed001_ga
preset: seed001
method: ga
reward: cte
pop: 32
sigma: 0.005
ga:                  # the method's own section
  truncation: 8
  elite_candidates: 3
budget_steps: 100000
