method: agbc
seed: 0
budget_minutes: null
device: auto
threads: null
eval_suites:
- circuit/val
eval_videos: true
data:
- results/quick/data/expert
search: ga
pop: 4
generations: 2
pc: 0.9
pm: 0.2
min_units: 3
max_units: 3
input_shape:
- 22
- 66
crop_top: 70
crop_bottom: 25
val_fraction: 0.2
test_data: []
proxy_epochs: 1
proxy_rows: 200
proxy_lr: 0.001
batch_size: 64
fitness: mae
tolerance: 0.1
final_epochs: 2
max_macs: null
cache: null
backend: local
workers: null
address: null
