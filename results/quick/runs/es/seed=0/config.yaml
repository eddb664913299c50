method: es
seed: 0
budget_minutes: null
device: auto
threads: null
eval_suites:
- circuit/val
eval_videos: true
preset: rays
policy:
  model:
    name: mlp
    sizes:
    - 16
    - 32
    - 1
  normalize: true
  obs_mode:
  - rays
  - proprio
  action_mode: steer
  camera_shape:
  - 80
  - 80
  cameras:
  - center
style: circuit
reward: cte
episodes: 2
episode_steps: 600
cte_limit: 1.75
random_start: true
selection:
  tracks: circuit/train
  episodes: 4
  steps: 1200
  every: null
  reward: null
pop: 48
sigma: 0.1
budget_steps: 150000
backend: local
workers: null
address: null
chunk: 16
es:
  variant: openai
  lr: 0.03
  l2: 0.005
