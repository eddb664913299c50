method: neat
seed: 0
budget_minutes: null
device: auto
threads: null
eval_suites:
- circuit/val
eval_videos: true
eval_pictures: true
preset: seed003
reproduction: purge
neat_config: null
neat_params: {}
pop: null
generations: 4
style: circuit
reward: checkpoints
episodes: 1
episode_steps: 1500
selection:
  tracks: circuit/train
  episodes: 4
  steps: 1200
  every: null
  reward: null
heldout_suite: seed003
