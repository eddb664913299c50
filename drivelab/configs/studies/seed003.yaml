# The NEAT driving paper: NEAT on 12 rays + velocities on ninety tracks (walled corridors, 90-degree
# corners), neat-python's reproduction against the NEAT driving paper's "purging the weak" and
# "no purging", 5 seeds x 10 generations of 50 genomes, evaluated on the seed003 suite.
# docs/neat_table.py prints the generations-to-a-lap table from the same runs.
name: seed003
description: NEAT with the NEAT driving paper's three reproduction schemes on ninety tracks.
seeds: [0, 1, 2, 3, 4]
suites: [seed003]
videos: true
learners:
  - {name: default, method: neat, title: "NEAT, neat-python's reproduction", set: {reproduction: default}}
  - {name: purge, method: neat, title: "NEAT, purging the weak", set: {reproduction: purge}}
  - {name: nopurge, method: neat, title: "NEAT, no purging", set: {reproduction: nopurge}}
tables:
  - title: "The NEAT driving paper: generations to the first lap"
    suite: seed003
    note: "A run that never laps is left out of the mean (the count says how many did)."
    columns:
      - {key: first_heldout_lap_generation, label: generations to a held-out lap, format: "{:.1f}"}
      - {key: first_train_lap_generation, label: generations to a training lap, format: "{:.1f}"}
      - {key: summary.mlhp_mean, label: seed003 MLHP, format: "{:.1%}"}
      - {key: summary.laps_mean, label: laps (final best)}
# The NEAT driving paper's claim that purging the weak beats no purging, measured on what
# every run has (a run that never laps has no "generations to a lap"): the laps its final
# best genome drives on the held-out seed003 tracks.
claims:
  - text: "Purging the weak laps more held-out tracks than no purging (final best genome)"
    suite: seed003
    key: summary.laps_mean
    better: [purge]
    worse: [nopurge]
  - text: "Purging the weak reaches a higher seed003 MLHP than no purging"
    suite: seed003
    key: summary.mlhp_mean
    format: "{:.1%}"
    better: [purge]
    worse: [nopurge]
