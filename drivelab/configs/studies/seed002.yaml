# The RC-car thesis on the rc profile: behavior cloning from human-like demonstrations (Tables 1-2)
# and DAgger against the incremental baseline from the weak model (Tables 3-5's method).
# docs/seed002_tables.py and docs/dagger_tables.py print the papers' table layouts; the
# DAgger grid (iterations x decay x length) is `drivelab train dagger --sweep ...`.
name: seed002
description: The RC-car thesis's imitation pipeline on the RC-car profile, evaluated on seed002-laps v2.
seeds: [0, 1, 2]
suites: [seed002-laps]
videos: true
recordings:
  human10: {driver: expert, demonstrator: human-like, realism: rc, style: circuit, laps: 10, every: 2,
            camera_shape: [160, 320]}
  weak2: {driver: expert, demonstrator: human-like, realism: rc, style: circuit, laps: 2, every: 1,
          camera_shape: [160, 320], seed: 1}
learners:
  - {name: pilotnet, method: bc, title: "PilotNet (steering)",
     set: {data: ["{recording:human10}"], cameras: [center], epochs: 6}}
  - {name: cnn_mlp, method: bc, title: "CNN+MLP (steering + throttle)",
     set: {data: ["{recording:human10}"], cameras: [center], epochs: 6, model: cnn_mlp,
           targets: steering_throttle}}
  - {name: memory_2x2, method: bc, title: "PilotNet + memory 2x2",
     set: {data: ["{recording:human10}"], cameras: [center], epochs: 6, memory: [2, 2]}}
  - {name: weak, method: bc, title: "PilotNet, 1 lap (DAgger's weak start)",
     set: {data: ["{recording:weak2}"], cameras: [center], epochs: 5, val_fraction: 0.5}}
  - {name: incremental, method: dagger, title: "weak + incremental baseline, 8 x 800",
     set: {init: "{run:weak}", baseline: incremental, data: "{recording:human10}", iterations: 8}}
  - {name: dagger, method: dagger, title: "weak + DAgger, 8 x 800, decay -0.02",
     set: {init: "{run:weak}", iterations: 8, decay: -0.02}}
tables:
  - title: "The RC-car thesis's Tables 1-2: behavior cloning on seed002-laps"
    suite: seed002-laps
    learners: [pilotnet, cnn_mlp, memory_2x2, weak]
    columns:
      - {key: summary.interventions_per_lap, label: interventions / lap}
      - {key: summary.mlhp_mean, label: MLHP, format: "{:.1%}"}
      - {key: summary.lap_time_mean, label: lap time s, format: "{:.1f}"}
      - {key: summary.autonomy, label: autonomy}
      - {key: selection_offline.mae, label: "val MAE (chose the epoch)", format: "{:.3f}"}
    # the thesis's Tables 1 and 2 (five laps of a real car on its one track; its lap times are
    # that track's, so only the interventions compare)
    paper_source: "the RC-car thesis's Tables 1 and 2: a real car, five laps of one track"
    paper:
      pilotnet: [0.6, null, null, null, null]
      cnn_mlp: [10.8, null, null, null, null]
      memory_2x2: [1.6, null, null, null, null]
  - title: "The RC-car thesis's Table 3's method: DAgger against the incremental baseline (N = 8, length 800)"
    suite: seed002-laps
    learners: [weak, incremental, dagger]
    columns:
      - {key: summary.interventions_per_lap, label: interventions / lap}
      - {key: summary.mlhp_mean, label: MLHP, format: "{:.1%}"}
    paper_source: "the RC-car thesis's Table 3, N = 8, decay -0.02"
    paper:
      incremental: [3.6, null]
      dagger: [2.4, null]
# The orderings the RC-car thesis reports (Tables 1, 2 and 3); the report gives each a verdict from 3 runs a side.
claims:
  - text: "Table 1: the simple CNN (PilotNet, steering) needs fewer interventions per lap than the CNN+MLP (steering + throttle)"
    suite: seed002-laps
    key: summary.interventions_per_lap
    higher_is_better: false
    better: [pilotnet]
    worse: [cnn_mlp]
  - text: "Table 2: PilotNet without frame memory needs fewer interventions per lap than with memory 2x2"
    suite: seed002-laps
    key: summary.interventions_per_lap
    higher_is_better: false
    better: [pilotnet]
    worse: [memory_2x2]
  - text: "Table 3: from the weak model, DAgger needs fewer interventions per lap than the incremental baseline (N = 8)"
    suite: seed002-laps
    key: summary.interventions_per_lap
    higher_is_better: false
    better: [dagger]
    worse: [incremental]
