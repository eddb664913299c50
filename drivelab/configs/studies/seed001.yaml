# The neuroevolution study's Tables 1-2: ES, GA, random search and Double DQN (and CMA-ES) training the
# the neuroevolution study's CNN (80x80 RGB, 15 steering bins, speed held) on road/train, each with reward
# Eq. 1 (cte) and Eq. 2 (cte_delta), 300,000 environment steps, evaluated on the seed001
# suite and road/test. ES and GA run at the three noise levels of their sweep (`drivelab
# train es --preset seed001 --sweep sigma`), as the neuroevolution study trains each at three variances;
# random search draws each network from its initialisation (no noise level), CMA-ES (not
# in the neuroevolution study) at ES's three (its step size plays the part of ES's noise). One seed: about
# 16 h on 2 cores (`--dry-run`); the cheap runs come first, so a study stopped part way has
# whole rows.
name: seed001
description: The neuroevolution study's methods against Double DQN, rewards Eq. 1 and Eq. 2, 300k steps.
seeds: [0]
suites: [seed001, road/test]
budget: {steps: 300000}
videos: true
learners:
  - {name: ga_eq1_0.002, method: ga, preset: seed001, title: "GA, Eq. 1, sigma 0.002", set: {reward: cte, sigma: 0.002}}
  - {name: ga_eq1_0.005, method: ga, preset: seed001, title: "GA, Eq. 1, sigma 0.005", set: {reward: cte, sigma: 0.005}}
  - {name: ga_eq1_0.01, method: ga, preset: seed001, title: "GA, Eq. 1, sigma 0.01", set: {reward: cte, sigma: 0.01}}
  - {name: ga_eq2_0.002, method: ga, preset: seed001, title: "GA, Eq. 2, sigma 0.002", set: {reward: cte_delta, sigma: 0.002}}
  - {name: ga_eq2_0.005, method: ga, preset: seed001, title: "GA, Eq. 2, sigma 0.005", set: {reward: cte_delta, sigma: 0.005}}
  - {name: ga_eq2_0.01, method: ga, preset: seed001, title: "GA, Eq. 2, sigma 0.01", set: {reward: cte_delta, sigma: 0.01}}
  - {name: rs_eq1, method: rs, preset: seed001, title: "random search, Eq. 1", set: {reward: cte}}
  - {name: rs_eq2, method: rs, preset: seed001, title: "random search, Eq. 2", set: {reward: cte_delta}}
  - {name: es_eq1_0.005, method: es, preset: seed001, title: "ES, Eq. 1, sigma 0.005", set: {reward: cte, sigma: 0.005}}
  - {name: es_eq1_0.02, method: es, preset: seed001, title: "ES, Eq. 1, sigma 0.02", set: {reward: cte, sigma: 0.02}}
  - {name: es_eq1_0.05, method: es, preset: seed001, title: "ES, Eq. 1, sigma 0.05", set: {reward: cte, sigma: 0.05}}
  - {name: es_eq2_0.005, method: es, preset: seed001, title: "ES, Eq. 2, sigma 0.005", set: {reward: cte_delta, sigma: 0.005}}
  - {name: es_eq2_0.02, method: es, preset: seed001, title: "ES, Eq. 2, sigma 0.02", set: {reward: cte_delta, sigma: 0.02}}
  - {name: es_eq2_0.05, method: es, preset: seed001, title: "ES, Eq. 2, sigma 0.05", set: {reward: cte_delta, sigma: 0.05}}
  - {name: cmaes_eq1_0.005, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 1, sigma 0.005", set: {reward: cte, sigma: 0.005}}
  - {name: cmaes_eq1_0.02, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 1, sigma 0.02", set: {reward: cte, sigma: 0.02}}
  - {name: cmaes_eq1_0.05, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 1, sigma 0.05", set: {reward: cte, sigma: 0.05}}
  - {name: cmaes_eq2_0.005, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 2, sigma 0.005", set: {reward: cte_delta, sigma: 0.005}}
  - {name: cmaes_eq2_0.02, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 2, sigma 0.02", set: {reward: cte_delta, sigma: 0.02}}
  - {name: cmaes_eq2_0.05, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 2, sigma 0.05", set: {reward: cte_delta, sigma: 0.05}}
  - {name: ddqn_eq1, method: ddqn, preset: seed001, title: "Double DQN, Eq. 1", set: {reward: cte}}
  - {name: ddqn_eq2, method: ddqn, preset: seed001, title: "Double DQN, Eq. 2", set: {reward: cte_delta}}
tables:
  - title: "The neuroevolution study's Table 1: trained with Eq. 1, the seed001 suite (20 roads, 1,200 steps, ends beyond 1.75 m, Eq. 1)"
    suite: seed001
    learners: [ga_eq1_0.002, ga_eq1_0.005, ga_eq1_0.01, rs_eq1, es_eq1_0.005, es_eq1_0.02, es_eq1_0.05, ddqn_eq1, cmaes_eq1_0.005, cmaes_eq1_0.02, cmaes_eq1_0.05]
    columns:
      - {key: summary.mlhp_mean, label: Avg MLHP, format: "{:.1%}"}
      - {key: summary.mlhp_best, label: Best MLHP, format: "{:.1%}"}
      - {key: summary.eval_mean, label: Avg Eval, format: "{:.1f}"}
      - {key: summary.eval_best, label: Best Eval, format: "{:.1f}"}
      - {key: summary.distance_mean, label: distance m, format: "{:.0f}"}
      - {key: steps, label: steps, format: "{:,.0f}"}
  - title: "The neuroevolution study's Table 2: trained with Eq. 2, the seed001 suite (the same roads, scored with Eq. 1)"
    suite: seed001
    learners: [ga_eq2_0.002, ga_eq2_0.005, ga_eq2_0.01, rs_eq2, es_eq2_0.005, es_eq2_0.02, es_eq2_0.05, ddqn_eq2, cmaes_eq2_0.005, cmaes_eq2_0.02, cmaes_eq2_0.05]
    columns:
      - {key: summary.mlhp_mean, label: Avg MLHP, format: "{:.1%}"}
      - {key: summary.mlhp_best, label: Best MLHP, format: "{:.1%}"}
      - {key: summary.eval_mean, label: Avg Eval, format: "{:.1f}"}
      - {key: summary.eval_best, label: Best Eval, format: "{:.1f}"}
      - {key: summary.distance_mean, label: distance m, format: "{:.0f}"}
      - {key: steps, label: steps, format: "{:,.0f}"}
  - title: "road/test: to the road's end, a safety driver returning the car to the lane"
    suite: road/test
    columns:
      - {key: summary.mlhp_mean, label: MLHP, format: "{:.1%}"}
      - {key: summary.interventions_per_km, label: interventions / km}
      - {key: summary.finished_fraction, label: finished, format: "{:.0%}"}
# The orderings the neuroevolution study claims; the report gives each pair a verdict
# (supported / contradicted / not resolved at n = ...), from 3 runs per learner on.
claims:
  - text: "Trained with Eq. 1, neuroevolution drives nearer the lane centre than Double DQN (Avg MLHP)"
    suite: seed001
    key: summary.mlhp_mean
    format: "{:.1%}"
    better: [ga_eq1_0.002, ga_eq1_0.005, ga_eq1_0.01, rs_eq1, es_eq1_0.005, es_eq1_0.02, es_eq1_0.05]
    worse: [ddqn_eq1]
  - text: "Trained with Eq. 1, neuroevolution scores a higher Avg Eval than Double DQN"
    suite: seed001
    key: summary.eval_mean
    format: "{:.1f}"
    better: [ga_eq1_0.002, ga_eq1_0.005, ga_eq1_0.01, rs_eq1, es_eq1_0.005, es_eq1_0.02, es_eq1_0.05]
    worse: [ddqn_eq1]
  - text: "Trained with Eq. 2, Double DQN scores a higher Avg Eval than neuroevolution"
    suite: seed001
    key: summary.eval_mean
    format: "{:.1f}"
    better: [ddqn_eq2]
    worse: [ga_eq2_0.002, ga_eq2_0.005, ga_eq2_0.01, rs_eq2, es_eq2_0.005, es_eq2_0.02, es_eq2_0.05]
