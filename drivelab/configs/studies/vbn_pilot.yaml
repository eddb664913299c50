# Does virtual batch normalization (Salimans et al. 2017) let neuroevolution train the
# neuroevolution study's CNN? Its argmax hardly depends on the image (a fresh network picks
# one action for 99.8 % of 400 road frames), so perturbed networks drive identical episodes.
# ES sigma 0.02 and GA sigma 0.01, Eq. 1, 300,000 steps, 3 seeds, each without and with VBN
# on a reference batch of 32 frames (the network then picks its modal action on about 31 %
# of the same frames; 64 and 128 frames give 31 and 30 % at 2x and 4x the cost). The
# verdicts decide whether the seeded study uses VBN.
# Result (docs/results.md): every ES run with VBN learned to drive through bends, none without
# (Avg Eval 277.7 against 64.5; not resolved at 3 seeds a side by Welch's interval, called
# supported by the bootstrap the verdicts used when the pilot decided), and the GA scored
# lower with it (180.4 against 259.5, not resolved), so seed001_seeds trains ES with VBN and
# the GA without: es_eq1_vbn and ga_eq1 here are that study's es_eq1 and ga_eq1, setting for
# setting, so their runs serve both.
name: vbn_pilot
description: Virtual batch normalization for ES and GA on the neuroevolution study's CNN, 3 seeds with and without.
seeds: [0, 1, 2]
suites: [seed001, road/test]
budget: {steps: 300000}
selection: {episodes: 4, steps: 1200}
videos: true
learners:
  - {name: es_eq1, method: es, preset: seed001, title: "ES, Eq. 1, sigma 0.02", set: {reward: cte, sigma: 0.02}}
  - {name: es_eq1_vbn, method: es, preset: seed001, title: "ES, Eq. 1, sigma 0.02, VBN",
     set: {reward: cte, sigma: 0.02, policy: {model: {vbn: 32}}}}
  - {name: ga_eq1, method: ga, preset: seed001, title: "GA, Eq. 1, sigma 0.01", set: {reward: cte, sigma: 0.01}}
  - {name: ga_eq1_vbn, method: ga, preset: seed001, title: "GA, Eq. 1, sigma 0.01, VBN",
     set: {reward: cte, sigma: 0.01, policy: {model: {vbn: 32}}}}
tables:
  - title: "VBN pilot: trained with Eq. 1, the seed001 suite"
    suite: seed001
    learners: [es_eq1, es_eq1_vbn, ga_eq1, ga_eq1_vbn]
    columns:
      - {key: summary.mlhp_mean, label: Avg MLHP, format: "{:.1%}"}
      - {key: summary.eval_mean, label: Avg Eval, format: "{:.1f}"}
      - {key: summary.distance_mean, label: Avg distance (m), format: "{:.0f}"}
  - title: "VBN pilot: road/test"
    suite: road/test
    learners: [es_eq1, es_eq1_vbn, ga_eq1, ga_eq1_vbn]
    columns:
      - {key: summary.interventions_per_km, label: Interventions per km, format: "{:.1f}"}
      - {key: summary.mlhp_mean, label: Avg MLHP, format: "{:.1%}"}
claims:
  - text: "VBN raises ES's Avg Eval"
    suite: seed001
    key: summary.eval_mean
    format: "{:.1f}"
    better: [es_eq1_vbn]
    worse: [es_eq1]
  - text: "VBN raises the GA's Avg Eval"
    suite: seed001
    key: summary.eval_mean
    format: "{:.1f}"
    better: [ga_eq1_vbn]
    worse: [ga_eq1]
  - text: "VBN raises ES's Avg MLHP"
    suite: seed001
    key: summary.mlhp_mean
    format: "{:.1%}"
    better: [es_eq1_vbn]
    worse: [es_eq1]
  - text: "VBN raises the GA's Avg MLHP"
    suite: seed001
    key: summary.mlhp_mean
    format: "{:.1%}"
    better: [ga_eq1_vbn]
    worse: [ga_eq1]
