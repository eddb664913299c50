# The neuroevolution study, Table 1: ES training the neuroevolution study's CNN from 80x80 RGB on road/train with Eq. 1.
#   drivelab train es --config configs/seed001_es.yaml --out runs/seed001_es
# Any field of es.Config (drivelab/learn/es.py) may be set; flags override.
preset: seed001
method: es
reward: cte          # Eq. 1; cte_delta for Eq. 2 (Table 2)
pop: 32
sigma: 0.02
es:                  # the method's own section
  variant: openai
  lr: 0.01
budget_steps: 100000
seed: 0
