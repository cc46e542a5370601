# A flood: 160 robots and a burst of 40 small tasks (sandbags) at once, a
# second burst of 15 pumping tasks two minutes later, one evacuation request
# the fleet cannot staff (INFEASIBLE), and an operator who switches the node to
# NSGA-II before the second burst and cancels one task.
# Run: launch_scripts/scenario.sh tests/scenarios/flood.yaml [--speed K] [--out DIR]
name: flood
description: many small tasks in a burst
seed: 5
sim:
  speed: 20
  duration: 1200
  stale_after_s: 30
node:
  params:
    population: 40
    iterations: 40
fleet:
  generate:
    - {count: 160, seed: 8, prefix: "f", battery: [0.5, 1.0]}
report:
  snapshots: [20, 150]
timeline:
  - at: 5
    count: 40           # a burst: flood-0 .. flood-39, all at t = 5 s
    spread: 0
    area: [100, 100, 900, 900]   # each target uniform in this rectangle (seeded)
    request:
      id: "flood-{i}"
      priority: 1
      max_robots: 4
      subtasks:
        - {name: sandbags, sensing: [0, 0, 0], actuating: [2, 0, 0], duration: 30}
  - at: 120
    count: 15
    spread: 1
    area: [200, 200, 800, 800]
    request:
      id: "pump-{i}"
      priority: 0
      max_robots: 4
      subtasks:
        - {name: pump, sensing: [1, 0, 0], actuating: [0, 2, 1], duration: 45}
  - at: 10
    request:
      id: evacuate-all
      priority: 2
      target: [500, 500, 0]
      subtasks:
        - {name: boats, sensing: [0, 0, 0], actuating: [0, 0, 5000], duration: 60}
  - at: 130
    cancel: pump-3
  # The operator switches the node to NSGA-II before the pumping burst.
  - at: 60
    set_param: {algorithm: nsga2}
expect:
  - assigned_within: {task: "flood-*", seconds: 120}
  - assigned_within: {task: "pump-*", seconds: 60}
  - status: {task: evacuate-all, is: INFEASIBLE}
    name: the evacuation is beyond the fleet
  - exclusive_members: true
  - completed_by: {task: "flood-*", seconds: 1000}
  - completed_by: {task: "pump-[0-24-9]*", seconds: 1000}
    name: every pump task but the cancelled one completed
