# Seed 001 Tables 1-2: ES, GA, random search, CMA-ES and Double DQN training the seed 001
# CNN (80x80 RGB, 15 steering bins, speed held) on road/train, each with reward Eq. 1
# (cte) and Eq. 2 (cte_delta), 300,000 environment steps, evaluated on the seed001 suite
# and road/test. The noise levels of the tables are each method's sweep
# (drivelab train es --preset seed001 --sweep sigma). On 2 cores this is about 22 hours
# (DDQN alone ~1.7 h a run: `--dry-run`); see docs/results.md for what has been run.
name: seed001
description: Seed 001's neuroevolution study against Double DQN, rewards Eq. 1 and Eq. 2, 300k steps.
seeds: [0, 1, 2]
suites: [seed001, road/test]
budget: {steps: 300000}
videos: true
learners:
  - {name: es_eq1, method: es, preset: seed001, title: "ES, Eq. 1", set: {reward: cte}}
  - {name: es_eq2, method: es, preset: seed001, title: "ES, Eq. 2", set: {reward: cte_delta}}
  - {name: ga_eq1, method: ga, preset: seed001, title: "GA, Eq. 1", set: {reward: cte}}
  - {name: ga_eq2, method: ga, preset: seed001, title: "GA, Eq. 2", set: {reward: cte_delta}}
  - {name: rs_eq1, method: rs, preset: seed001, title: "random search, Eq. 1", set: {reward: cte}}
  - {name: rs_eq2, method: rs, preset: seed001, title: "random search, Eq. 2", set: {reward: cte_delta}}
  - {name: cmaes_eq1, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 1", set: {reward: cte}}
  - {name: cmaes_eq2, method: cmaes, preset: seed001, title: "CMA-ES, Eq. 2", set: {reward: cte_delta}}
  - {name: ddqn_eq1, method: ddqn, preset: seed001, title: "Double DQN, Eq. 1", set: {reward: cte}}
  - {name: ddqn_eq2, method: ddqn, preset: seed001, title: "Double DQN, Eq. 2", set: {reward: cte_delta}}
tables:
  - title: "Seed 001 Table 1: the seed001 suite (1,200 steps, ends beyond 1.75 m)"
    suite: seed001
    columns:
      - {key: summary.mlhp_mean, label: MLHP, format: "{:.1%}"}
      - {key: summary.distance_mean, label: distance m, format: "{:.0f}"}
      - {key: summary.eval_mean, label: Eval, format: "{:.0f}"}
      - {key: steps, label: steps, format: "{:,.0f}"}
  - title: "Seed 001 Table 2: road/test (to the road's end, safety driver)"
    suite: road/test
    columns:
      - {key: summary.mlhp_mean, label: MLHP, format: "{:.1%}"}
      - {key: summary.interventions_per_km, label: interventions / km}
      - {key: summary.finished_fraction, label: finished, format: "{:.0%}"}
