method: cmaes
seed: 4
budget_minutes: null
device: auto
threads: null
eval_suites:
- seed001
- road/test
eval_videos: false
eval_pictures: true
preset: seed001
policy:
  model:
    name: atari_cnn
    input_shape:
    - 80
    - 80
    outputs: 15
  normalize: false
  obs_mode: camera
  action_mode: discrete
  camera_shape:
  - 80
  - 80
  cameras:
  - center
style: road
reward: cte_delta
episodes: 1
episode_steps: 600
cte_limit: 1.75
random_start: false
selection:
  tracks: null
  episodes: 4
  steps: 1200
  every: null
  reward: null
pop: 32
sigma: 0.02
budget_steps: 300000
backend: local
workers: null
address: null
chunk: 8
cmaes:
  diagonal_above: 1000
