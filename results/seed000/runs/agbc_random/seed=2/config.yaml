method: agbc
seed: 2
budget_minutes: null
device: auto
threads: null
eval_suites:
- seed002-laps
eval_videos: false
eval_pictures: true
data:
- results/seed000/data/human5
search: random
pop: 6
generations: 4
pc: 0.9
pm: 0.2
min_units: 3
max_units: 10
input_shape:
- 66
- 200
crop_top: 70
crop_bottom: 25
val_fraction: 0.2
test_data:
- results/seed000/data/human_test
proxy_epochs: 1
proxy_rows: 800
proxy_lr: 0.001
batch_size: 64
fitness: mae
tolerance: 0.1
final_epochs: 3
max_macs: 1000000000.0
cache: null
backend: pool
workers: 2
address: null
