method: ddqn
seed: 0
budget_minutes: null
device: auto
threads: null
eval_suites:
- circuit/val
eval_videos: true
preset: rays
model:
  name: mlp
  sizes:
  - 16
  - 64
  - 64
  - 15
  norm:
  - - 0.5
    - 0.5
    - 0.5
    - 0.5
    - 0.5
    - 0.5
    - 0.5
    - 0.5
    - 0.5
    - 0.5
    - 0.5
    - 0.5
    - 8.0
    - 0.0
    - 0.0
    - 0.0
  - - 0.3
    - 0.3
    - 0.3
    - 0.3
    - 0.3
    - 0.3
    - 0.3
    - 0.3
    - 0.3
    - 0.3
    - 0.3
    - 0.3
    - 3.0
    - 0.2
    - 0.5
    - 2.0
obs_mode:
- rays
- proprio
camera_shape:
- 80
- 80
frame_stack: 1
grey: false
style: circuit
reward: cte
episode_steps: 1200
cte_limit: 1.75
random_start: true
num_envs: 8
buffer_size: 100000
batch_size: 64
learning_starts: 1000
gamma: 0.99
lr: 0.0003
eps_start: 1.0
eps_end: 0.02
eps_steps: 20000
target_sync: 1000
loss: mse
train_every: 2
grad_clip: 10.0
budget_steps: 40000
selection:
  tracks: circuit/train
  episodes: 4
  steps: 1200
  every: 25000
  reward: null
checkpoint_every: 200000
