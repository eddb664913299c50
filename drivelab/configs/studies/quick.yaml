# Every method of drivelab on the same circuits, the same suite and one set of metrics,
# at budgets small enough for a short run on 2 cores (make demo runs this; the README
# gives the measured time).
# The neuroevolution methods and DDQN get the same environment steps; NEAT counts
# generations, behavior cloning epochs, DAgger iterations (the report's budget column).
name: quick
description: >
  Every method on circuit/train, evaluated on circuit/val (20 held-out circuits, 1,200
  steps each, an episode ends when the car leaves the track). Small budgets: a smoke
  test of the comparison, not a verdict on the methods.
seeds: [0, 1]
suites: [circuit/val]
budget: {steps: 150000}
# The report suite uses all 20 validation circuits, which drivelab never lets a run select
# on; so here every learner that selects does it on the first 4 training circuits (a test
# suite would be disjoint too, but its 3-lap episodes would triple the demo's time).
selection: {tracks: circuit/train}
videos: true
recordings:
  expert:   # what the imitation learners learn from: 4 laps of the programmed expert, 10 Hz
    driver: expert
    style: circuit
    laps: 4
    camera_shape: [80, 160]
    every: 2
    recovery: true
learners:
  - {name: es, method: es, preset: rays, title: "OpenAI ES (rays)", set: {style: circuit}}
  - {name: ga, method: ga, preset: rays, title: "GA (rays)", set: {style: circuit}}
  - {name: rs, method: rs, preset: rays, title: "random search (rays)", set: {style: circuit}}
  - {name: cmaes, method: cmaes, preset: rays, title: "CMA-ES (rays)", set: {style: circuit}}
  - {name: neat, method: neat, title: "NEAT (rays)", set: {style: circuit, generations: 4}}
  - {name: ddqn, method: ddqn, preset: rays, title: "Double DQN (rays)", set: {style: circuit, budget_steps: 40000,
                                                                            eps_steps: 20000}}
  - name: bc
    method: bc
    title: "behavior cloning (PilotNet, camera)"
    set: {data: ["{recording:expert}"], epochs: 3, cameras: [center]}
  - name: dagger
    method: dagger
    title: "DAgger from the bc run (camera)"
    set: {init: "{run:bc}", iterations: 2, iteration_length: 300, expert: pure-pursuit, realism: none,
          keep_best: false}
  - name: agbc  # one seed: the searched network can be wide at full resolution, slow to train on CPU
    method: agbc
    title: "AGBC searched CNN (camera)"
    seeds: [0]
    set: {data: ["{recording:expert}"], pop: 4, generations: 2, max_units: 3, input_shape: [22, 66],
          proxy_epochs: 1, proxy_rows: 200, final_epochs: 2}
