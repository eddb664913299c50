# Seed 000 Table 1's hand-designed baselines on drivelab data: PilotNet, ResNet, VGG and
# DenseNet-BC trained with one recipe on human-like demonstrations on circuits, compared
# offline (in each run's result.json) and closed loop on seed002-laps, against AGBC's
# searched network and the random-search control over the same space with the same budget.
# Sized for 2 cores (about 70 minutes): every network sees 33x100 inputs (half of PilotNet's
# 66x200 each way), and each search is 8 genomes x 6 generations with a one-epoch proxy on
# 1,000 rows; seed 000 searched 20 x 20 for 35 GPU-days. On more compute, drop the
# input_shape lines (66x200) and raise pop, generations and proxy_rows.
name: seed000
description: Seed 000's baselines for AGBC, one recipe, evaluated closed loop.
seeds: [0]
suites: [seed002-laps]
videos: true
recordings:
  human10: {driver: expert, demonstrator: human-like, realism: rc, style: circuit, laps: 10, every: 2,
            camera_shape: [160, 320]}
learners:
  - {name: pilotnet, method: bc, title: PilotNet, set: {data: ["{recording:human10}"], cameras: [center], epochs: 6,
                                                       input_shape: [33, 100]}}
  - {name: resnet, method: bc, title: ResNet, set: {data: ["{recording:human10}"], cameras: [center], epochs: 6,
                                                   model: resnet, input_shape: [33, 100]}}
  - {name: vgg, method: bc, title: VGG, set: {data: ["{recording:human10}"], cameras: [center], epochs: 6, model: vgg,
                                             input_shape: [33, 100]}}
  - {name: densenet_bc, method: bc, title: DenseNet-BC, set: {data: ["{recording:human10}"], cameras: [center],
                                                             epochs: 6, model: densenet_bc, input_shape: [33, 100]}}
  - {name: agbc, method: agbc, title: "AGBC (searched)", set: {data: ["{recording:human10}"], pop: 8,
                                                             generations: 6, proxy_epochs: 1, proxy_rows: 1000,
                                                             final_epochs: 6, input_shape: [33, 100]}}
  - {name: agbc_random, method: agbc, title: "random search (same space, same budget)",
     set: {data: ["{recording:human10}"], search: random, pop: 8, generations: 6, proxy_epochs: 1,
           proxy_rows: 1000, final_epochs: 6, input_shape: [33, 100]}}
tables:
  - title: "Seed 000 Table 1: one recipe, offline and closed loop"
    suite: seed002-laps
    columns:
      - {key: offline.mae, label: val MAE, format: "{:.3f}"}
      - {key: offline.acc_0.1, label: "acc within 0.1", format: "{:.1%}"}
      - {key: parameters, label: parameters, format: "{:,.0f}"}
      - {key: summary.interventions_per_lap, label: interventions / lap}
