method: ddqn
seed: 1
budget_minutes: null
device: auto
threads: null
eval_suites:
- seed001
- road/test
eval_videos: false
eval_pictures: true
preset: seed001
model:
  name: atari_cnn
  input_shape:
  - 80
  - 80
  outputs: 15
obs_mode: camera
camera_shape:
- 80
- 80
frame_stack: 1
grey: false
style: road
reward: cte
episode_steps: 1200
cte_limit: 1.75
random_start: false
num_envs: 1
buffer_size: 10000
batch_size: 64
learning_starts: 100
gamma: 0.99
lr: 0.0001
eps_start: 1.0
eps_end: 0.02
eps_steps: 10000
target_sync: episode
loss: mse
train_every: 1
grad_clip: 10.0
budget_steps: 300000
selection:
  tracks: null
  episodes: 4
  steps: 1200
  every: null
  reward: null
checkpoint_every: 20000
checkpoint_minutes: 10.0
