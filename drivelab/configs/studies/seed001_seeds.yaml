# The neuroevolution study's Tables 1 and 2 with seeds: each method at its best noise level
# of the one-seed study (configs/studies/seed001.yaml: ES sigma 0.02, GA sigma 0.01, CMA-ES
# sigma 0.02, random search), each with Eq. 1 and Eq. 2, 5 seeds, 300,000 environment
# steps; Double DQN with each reward, 3 seeds (about 4 h a run on 2 cores: the long pole).
# One selection rule for every learner: 4 validation roads of 1,200 steps, scored with the
# run's own training reward (so an Eq. 2 run selects with Eq. 2), each generation for the
# neuroevolution methods and every 20,000 steps for Double DQN. The report gives each of
# the paper's claimed orderings a verdict from the seeds.
# ES uses virtual batch normalization on 32 reference frames, as the VBN pilot decided
# (configs/studies/vbn_pilot.yaml: every ES run with it learned to drive through bends, none
# without, and the GA scored lower with it, so the GA keeps the network without it; CMA-ES
# and random search were not piloted and keep it too). The pilot's ES-with-VBN and GA runs have these learners'
# settings exactly, so they are this study's seeds 0-2 of es_eq1 and ga_eq1.
name: seed001_seeds
description: The neuroevolution study's Tables 1 and 2 over seeds, one selection rule for every learner.
seeds: [0, 1, 2, 3, 4]
suites: [seed001, road/test]
budget: {steps: 300000}
selection: {episodes: 4, steps: 1200}
videos: true
learners:
  - {name: ga_eq1, method: ga, preset: seed001, title: "GA, Eq. 1, sigma 0.01", set: {reward: cte, sigma: 0.01}}
  - {name: rs_eq1, method: rs, preset: seed001, title: "random search, Eq. 1", set: {reward: cte}}
  - {name: es_eq1, method: es, preset: seed001, title: "ES, Eq. 1, sigma 0.02, VBN",
     set: {reward: cte, sigma: 0.02, policy: {model: {vbn: 32}}}}
  - {name: cmaes_eq1, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 1, sigma 0.02", set: {reward: cte, sigma: 0.02}}
  - {name: ga_eq2, method: ga, preset: seed001, title: "GA, Eq. 2, sigma 0.01", set: {reward: cte_delta, sigma: 0.01}}
  - {name: rs_eq2, method: rs, preset: seed001, title: "random search, Eq. 2", set: {reward: cte_delta}}
  - {name: es_eq2, method: es, preset: seed001, title: "ES, Eq. 2, sigma 0.02, VBN",
     set: {reward: cte_delta, sigma: 0.02, policy: {model: {vbn: 32}}}}
  - {name: cmaes_eq2, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 2, sigma 0.02", set: {reward: cte_delta, sigma: 0.02}}
  - {name: ddqn_eq1, method: ddqn, preset: seed001, title: "Double DQN, Eq. 1", seeds: [0, 1, 2], set: {reward: cte}}
  - {name: ddqn_eq2, method: ddqn, preset: seed001, title: "Double DQN, Eq. 2", seeds: [0, 1, 2], set: {reward: cte_delta}}
tables:
  - title: "Table 1 over seeds: trained with Eq. 1, the seed001 suite"
    suite: seed001
    learners: [ga_eq1, rs_eq1, es_eq1, cmaes_eq1, ddqn_eq1]
    columns:
      - {key: summary.mlhp_mean, label: Avg MLHP, format: "{:.1%}"}
      - {key: summary.mlhp_best, label: Best MLHP, format: "{:.1%}"}
      - {key: summary.eval_mean, label: Avg Eval, format: "{:.1f}"}
      - {key: summary.eval_best, label: Best Eval, format: "{:.1f}"}
    # the paper's Table 1 (MLHP as fractions, the columns' units); it has no CMA-ES
    paper_source: "the neuroevolution study's Table 1: 100 training episodes, 20 test episodes"
    paper:
      ga_eq1: [0.9479, 0.9566, 358.47, 910.02]
      rs_eq1: [0.9593, 0.9787, 403.54, 592.89]
      es_eq1: [0.9713, 0.9835, 154.87, 365.13]
      ddqn_eq1: [0.8189, 0.9018, 141.23, 448.89]
  - title: "Table 2 over seeds: trained with Eq. 2, the seed001 suite (scored with Eq. 1)"
    suite: seed001
    learners: [ga_eq2, rs_eq2, es_eq2, cmaes_eq2, ddqn_eq2]
    columns:
      - {key: summary.mlhp_mean, label: Avg MLHP, format: "{:.1%}"}
      - {key: summary.mlhp_best, label: Best MLHP, format: "{:.1%}"}
      - {key: summary.eval_mean, label: Avg Eval, format: "{:.1f}"}
      - {key: summary.eval_best, label: Best Eval, format: "{:.1f}"}
    paper_source: "the neuroevolution study's Table 2: trained with Eq. 2, tested with Eq. 1"
    paper:
      ga_eq2: [0.8674, 0.9714, 100.55, 301.52]
      rs_eq2: [0.9455, 0.9683, 223.2, 719.86]
      es_eq2: [0.9384, 0.9729, 107.96, 357.55]
      ddqn_eq2: [0.753, 0.8316, 242.006, 436.88]
claims:
  - text: "Trained with Eq. 1, neuroevolution drives nearer the lane centre than Double DQN (Avg MLHP)"
    suite: seed001
    key: summary.mlhp_mean
    format: "{:.1%}"
    better: [ga_eq1, rs_eq1, es_eq1]
    worse: [ddqn_eq1]
  - text: "Trained with Eq. 1, neuroevolution scores a higher Avg Eval than Double DQN"
    suite: seed001
    key: summary.eval_mean
    format: "{:.1f}"
    better: [ga_eq1, rs_eq1, es_eq1]
    worse: [ddqn_eq1]
  - text: "Trained with Eq. 2, Double DQN scores a higher Avg Eval than neuroevolution"
    suite: seed001
    key: summary.eval_mean
    format: "{:.1f}"
    better: [ddqn_eq2]
    worse: [ga_eq2, rs_eq2, es_eq2]
