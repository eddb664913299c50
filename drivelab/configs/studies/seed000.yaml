# The AGBC paper's Table 1's hand-designed baselines on drivelab data: PilotNet, ResNet, VGG and
# DenseNet-BC trained with one recipe on human-like demonstrations on circuits, compared
# offline (in each run's result.json) and closed loop on seed002-laps, against AGBC's
# searched network and the random-search control over the same space with the same budget.
# Sized for 2 cores (one seed: 3 h 35 min measured; the three seeds here: --dry-run says 5 h 26 min): 5 laps of data at
# PilotNet's 66x200 input, 3 epochs for every network, and each search 6 genomes x 4 generations with a one-epoch
# proxy on 800 rows, and genomes of at most 1 G multiply-accumulates per image (DenseNet-BC,
# the costliest network here, takes 0.93 G; the space's widest genomes 30 G, over 20
# minutes each), proxies trained two at a time (the pool backend, one core each: 1.47x the
# genomes per hour of one at a time, benchmarks/bench_agbc.py); the AGBC paper searched 20 x 20 for 35
# GPU-days. On more compute raise max_macs, laps, epochs, final_epochs, pop, generations
# and proxy_rows (10 laps, 6 epochs and 10 x 10 on 2,000 rows is about 8 h 40 min here:
# --dry-run says).
name: seed000
description: The AGBC paper's baselines for AGBC, one recipe, evaluated closed loop.
seeds: [0, 1, 2]  # 3 runs a learner, so every claim gets a verdict (DenseNet-BC: one, below)
suites: [seed002-laps]
videos: true
recordings:
  human5: {driver: expert, demonstrator: human-like, realism: rc, style: circuit, laps: 5, every: 2,
           camera_shape: [160, 320]}
  # the test drive: 2 laps on validation circuits, which nothing else here trains, selects or
  # is evaluated on; every learner's offline metrics come from it (the held-out drives of
  # human5 choose the epoch and score AGBC's search, and are reported as selection_offline)
  human_test: {driver: expert, demonstrator: human-like, realism: rc, style: circuit, tracks: circuit/val, laps: 2,
               every: 2, camera_shape: [160, 320]}
learners:
  - {name: pilotnet, method: bc, title: PilotNet, set: {data: ["{recording:human5}"], test_data: ["{recording:human_test}"], cameras: [center], epochs: 3}}
  - {name: resnet, method: bc, title: ResNet, set: {data: ["{recording:human5}"], test_data: ["{recording:human_test}"], cameras: [center], epochs: 3,
                                                   model: resnet}}
  - {name: vgg, method: bc, title: VGG, set: {data: ["{recording:human5}"], test_data: ["{recording:human_test}"], cameras: [center], epochs: 3, model: vgg}}
  - {name: agbc, method: agbc, title: "AGBC (searched)", set: {data: ["{recording:human5}"], test_data: ["{recording:human_test}"], pop: 6,
                                                             generations: 4, proxy_epochs: 1, proxy_rows: 800,
                                                             final_epochs: 3, max_macs: 1.0e+9,
                                                             backend: pool, workers: 2}}
  - {name: agbc_random, method: agbc, title: "random search (same space, same budget)",
     set: {data: ["{recording:human5}"], test_data: ["{recording:human_test}"], search: random, pop: 6, generations: 4, proxy_epochs: 1,
           proxy_rows: 800, final_epochs: 3, max_macs: 1.0e+9, backend: pool, workers: 2}}
  # DenseNet-BC last: the longest job (a study cut off keeps the others)
  # one seed: over 2 hours a run here; its claims stay "not resolved at n = 1"
  - {name: densenet_bc, method: bc, title: DenseNet-BC, seeds: [0],
     set: {data: ["{recording:human5}"], test_data: ["{recording:human_test}"], cameras: [center], epochs: 3, model: densenet_bc}}
tables:
  - title: "The AGBC paper's Table 1: one recipe, offline and closed loop"
    suite: seed002-laps
    columns:
      - {key: offline.mae, label: test MAE, format: "{:.3f}"}
      - {key: offline.acc_0.1, label: "test acc within 0.1", format: "{:.1%}"}
      - {key: selection_offline.mae, label: selection MAE, format: "{:.3f}"}
      - {key: parameters, label: parameters, format: "{:,.0f}"}
      - {key: summary.interventions_per_lap, label: interventions / lap}
# The orderings the AGBC paper claims; the report gives each pair a verdict from 3 runs a side.
claims:
  - text: "AGBC's searched network has a lower MAE on the test drive than every hand-designed network and random search"
    key: offline.mae
    higher_is_better: false
    format: "{:.3f}"
    better: [agbc]
    worse: [pilotnet, resnet, vgg, densenet_bc, agbc_random]
  - text: "AGBC's searched network needs fewer interventions per lap than every hand-designed network and random search"
    suite: seed002-laps
    key: summary.interventions_per_lap
    higher_is_better: false
    better: [agbc]
    worse: [pilotnet, resnet, vgg, densenet_bc, agbc_random]
