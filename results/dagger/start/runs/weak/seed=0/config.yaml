method: bc
seed: 0
budget_minutes: null
device: auto
threads: null
eval_suites:
- seed002-laps
eval_videos: true
eval_pictures: true
data:
- results/dagger/start/data/weak2
model:
  name: pilotnet
targets: steering
cameras:
- center
side_correction: 0.2
crop_top: 70
crop_bottom: 25
input_shape:
- 66
- 200
memory:
- 1
- 1
augment: true
balance: upsample
recovery_drop: 0
optimizer: adam
lr: 0.0003
momentum: 0.9
weight_decay: 0.0005
loss: mae
epochs: 5
batch_size: 128
val_fraction: 0.5
val_drives: null
test_data: []
patience: 3
skip_bad: false
cache_dir: null
throttle: null
backbone_weights: null
