# The rays preset with the GA on a process pool of two workers (fitnesses equal the local backend's).
#   drivelab train ga --config configs/rays_ga_pool.yaml --out runs/rays_ga
preset: rays
method: ga
backend: pool
workers: 2
budget_steps: 2000000
