method: neat
seed: 3
budget_minutes: null
device: auto
threads: null
eval_suites:
- seed003
eval_videos: false
eval_pictures: true
preset: seed003
reproduction: purge
neat_config: null
neat_params: {}
pop: null
generations: 30
style: ninety
reward: checkpoints
episodes: 8
episode_steps: 1500
selection:
  tracks: null
  episodes: 4
  steps: 1200
  every: null
  reward: null
heldout_suite: seed003
