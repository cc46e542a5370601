# Parameters of coalition_node (ROS 2 parameter file; the defaults).
#   coalition_node --ros-args --params-file params/coalition_node.yaml
# The node reads the section of its own name (also /<ns>/<name>) and /**.
# Every parameter can be changed at run time with `ros2 param set` (except the
# read-only capabilities_depth and state_dir), and the new value applies to later
# requests. An unknown name or value stops the node with a message naming it.
coalition_node:
  ros__parameters:
    # Search algorithm: qmopso (the paper's), nsga2, spea2 or exact (the exact
    # front within the thresholds, see exact_time_limit_s).
    algorithm: qmopso
    # QMOPSO profile: scaled (made for 10,000+ candidates) or paper (Table I only).
    profile: scaled
    # Population (swarm) size, >= 2.
    population: 100
    # Iterations after the initial population, >= 0.
    iterations: 100
    # PSO constants (Table I); w, c1, c2 >= 0.
    w: 0.25
    c1: 0.25
    c2: 0.5
    # QMOPSO alpha and beta, each in (0, 1), alpha + beta = 1
    # (setting one alone sets the other to its complement).
    alpha: 0.3
    beta: 0.7
    # Filtering rule used when a request's min_battery is < 0, in [0, 1].
    min_battery: 0.4
    # Feasibility degree weights W_T and W_C, each in [0, 1], summing to 1.
    feasibility_weight_t: 0.5
    feasibility_weight_c: 0.5
    # PROMETHEE II weights used when a request's weights are all 0 (>= 0, not all 0).
    weight_time: 1.0
    weight_cost: 0.0
    weight_robots: 0.0
    # A robot silent on battery and pose for longer than this goes OFFLINE (s, > 0).
    stale_after_s: 5.0
    # Depth of the fleet/capabilities reader (>= 1; read-only once running).
    capabilities_depth: 10000
    # Period of coalition/fleet_status (s, > 0). Staleness (and the repair of
    # coalitions that lost a member) is checked every 0.1 s, or this often if shorter.
    status_period_s: 1.0
    # Base seed; each task's seed derives from it and the task id.
    seed: 1
    # Threads of a solve (0..=1024; 0: every core). The answer is the same for any
    # number; fewer threads leave more CPU to the rest of the machine.
    solver_threads: 0
    # Wall-time budget of a solve's search in ms (0..=3600000; 0: the configured
    # iterations). At the budget the search stops between iterations and answers
    # with the best front found so far; the exact extremes are seeded first, so
    # they are always in it.
    solve_budget_ms: 0
    # Coverage mode of requests whose `coverage` field is COVERAGE_DEFAULT (0):
    # subtasks (every sub-task is staffed by its own team covering its requirement
    # and locational constraints) or task (the paper's model: the whole coalition
    # covers the sum of the sub-tasks; a sub-task may be left uncovered).
    coverage: subtasks
    # Time limit of algorithm exact (s, >= 0; 0: none). When it is reached the
    # answer is the best front found so far (not proven optimal), never an error.
    exact_time_limit_s: 10.0
    # Requests solved at once, each on a snapshot of the idle fleet, committed in
    # arrival order (0..=1024; 0: as many as solver_threads; 1: one at a time, each
    # solve on all solver_threads). See docs/concurrency.md.
    concurrent_solves: 0
    # Requests pending together are planned together as one wave (docs/planning.md):
    # each request gets its answer as today, from a joint plan of the wave (higher
    # priority first, then the least summed arrival). false: each request alone, in
    # arrival order (first come, first served).
    plan_together: true
    # Seconds a request waits for others to be planned with it (0..=10): until none
    # has arrived for this long, at most ten times this after the first of the wave.
    planning_window_s: 0.005
    # A request that no idle robots can staff may take members of committed tasks of
    # strictly lower priority; those tasks are repaired from other robots, or answered
    # again (a new revision) with a reason naming the task that took their robots.
    preemption: true
    # Requests received and not answered yet (1..=1000000); a request beyond it is
    # answered REJECTED naming max_queued_requests and changes nothing.
    max_queued_requests: 10000
    # Directory of the crash-safe state journal (created if missing; read-only
    # once running). "" keeps no state: a restart forgets tasks and coalitions.
    # With a directory, accepted requests, answers, coalitions and repairs are
    # journaled (fsync'ed before the answer is published) and restored on start.
    state_dir: ""
    # RViz markers on coalition/markers (visualization_msgs/MarkerArray): at most
    # this many updates a second, in [0, 100]; 0 publishes none.
    markers_rate_hz: 1.0
    # frame_id of the markers: the frame the robots' positions are given in.
    markers_frame_id: map
    # Takeover order among the node's instances under one namespace (read-only):
    # the lowest rank among the live standbys takes over (docs/failover.md).
    instance_rank: 0
    # Seconds the active instance may be silent on coalition/leader before a
    # standby takes over (0.01..60); every instance announces itself every lease / 5.
    failover_lease_s: 0.5
