# Past the NEAT driving paper: a NEAT setting that generalises to tracks it never drove. The paper
# trained on one track; its final best genomes lap 0-13 % of the 20 held-out seed003 tracks here.
# Each genome now drives several ninety/train tracks a generation (drawn once by the seed), for
# 30 generations of 50 genomes. Aim: final best genomes that lap at least half of the seed003
# tracks in at least 3 of 5 seeds. The selection rule and the held-out suite are the seed003
# study's.
name: seed003_general
description: NEAT on several training tracks per genome, 30 generations, judged on the held-out seed003 tracks.
seeds: [0, 1, 2, 3, 4]
suites: [seed003]
videos: true
learners:
  - {name: purge_4tracks, method: neat, title: "NEAT, purging the weak, 4 training tracks, 30 generations",
     set: {reproduction: purge, episodes: 4, generations: 30}}
  - {name: default_4tracks, method: neat, title: "NEAT, neat-python's reproduction, 4 training tracks, 30 generations",
     set: {reproduction: default, episodes: 4, generations: 30}}
  - {name: purge_8tracks, method: neat, title: "NEAT, purging the weak, 8 training tracks, 30 generations",
     set: {reproduction: purge, episodes: 8, generations: 30}}
tables:
  - title: "NEAT on several training tracks: the held-out seed003 tracks"
    suite: seed003
    columns:
      - {key: summary.laps_mean, label: held-out tracks lapped (final best), format: "{:.0%}"}
      - {key: summary.mlhp_mean, label: seed003 MLHP, format: "{:.1%}"}
      - {key: summary.distance_mean, label: distance (m), format: "{:.0f}"}
      - {key: first_heldout_lap_generation, label: generations to a held-out lap, format: "{:.1f}"}
claims:
  - text: "Eight training tracks lap more held-out tracks than four (purging, final best genome)"
    suite: seed003
    key: summary.laps_mean
    better: [purge_8tracks]
    worse: [purge_4tracks]
  - text: "Purging laps more held-out tracks than neat-python's reproduction (4 training tracks)"
    suite: seed003
    key: summary.laps_mean
    better: [purge_4tracks]
    worse: [default_4tracks]
