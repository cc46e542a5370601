# An earthquake: 300 robots (a spread-out fleet and a depot), four sites
# requested within a minute, members that go silent or break down on their
# way (the node repairs each coalition with an idle robot, which drives to the
# site), the silent ones coming back later, and every site's work done. The
# hospital is the most urgent (priority 3, a deadline), the market the least.
# Run: launch_scripts/scenario.sh tests/scenarios/earthquake.yaml [--speed K] [--out DIR]
name: earthquake
description: four sites after an earthquake; failures on the way and their repairs
seed: 11
sim:
  speed: 20             # 1 wall second = 20 simulated seconds
  duration: 1500        # the play ends here at the latest (simulated s)
  stale_after_s: 30     # silent this long -> OFFLINE (the node gets 30 / speed)
node:
  params:
    population: 60
    iterations: 60
fleet:
  generate:
    - {count: 220, seed: 21, prefix: "u", battery: [0.5, 1.0]}
    - {count: 80, seed: 22, prefix: "d", area: [0, 0, 200, 200], battery: [0.8, 1.0]}
report:
  snapshots: [60, 200]
timeline:
  - at: 5
    request:
      id: quake-hospital
      priority: 3
      deadline: 900         # seconds: the last member there by then
      target: [700, 750, 0]
      max_robots: 20
      subtasks:
        - {name: search, sensing: [10, 8, 0], actuating: [0, 0, 0], duration: 90}
        - {name: rescue, sensing: [0, 0, 0], actuating: [8, 8, 0], duration: 120}
        - {name: medical, sensing: [0, 0, 4], actuating: [0, 0, 6], duration: 60}
  - at: 10
    request:
      id: quake-school
      priority: 2
      target: [250, 800, 0]
      max_robots: 20
      subtasks:
        - {name: search, sensing: [8, 8, 0], actuating: [0, 0, 0], duration: 90}
        - {name: rescue, sensing: [0, 0, 0], actuating: [8, 6, 0], duration: 120}
  - at: 20
    request:
      id: quake-bridge
      priority: 1
      target: [800, 200, 0]
      max_robots: 15
      subtasks:
        - {name: inspect, sensing: [5, 0, 8], actuating: [0, 0, 0], duration: 60}
        - {name: shore-up, sensing: [0, 0, 0], actuating: [0, 10, 6], duration: 150}
  - at: 60
    request:
      id: quake-market
      priority: 0
      target: [450, 450, 0]
      max_robots: 10
      subtasks:
        - {name: search, sensing: [4, 4, 4], actuating: [2, 2, 2], duration: 60}
  # Two hospital members go silent on their way; they come back at 400 s.
  - after: {assigned: quake-hospital, delay: 15}
    silence: {member_of: quake-hospital, count: 2, travelling: true}
    label: hospital-lost
  - at: 400
    resume: {fault: hospital-lost}
  # A bridge member breaks down on its way (FAILED names it).
  - after: {assigned: quake-bridge, delay: 20}
    fail: {member_of: quake-bridge, travelling: true}
  # A school member goes silent, and comes back before the work is done.
  - after: {assigned: quake-school, delay: 25}
    silence: {member_of: quake-school, travelling: true}
    label: school-lost
  - at: 300
    resume: {fault: school-lost}
expect:
  - assigned_within: {task: "quake-*", seconds: 60}
  - repaired: {task: quake-hospital}
  - repaired: {task: quake-bridge}
  - repaired: {task: quake-school}
  - replacement_arrived: {task: quake-hospital}
    name: a replacement reaches the hospital
  - exclusive_members: true
  - completed_by: {task: "quake-*", seconds: 1400}
