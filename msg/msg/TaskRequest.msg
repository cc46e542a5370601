# An operator's request for a coalition.
std_msgs/Header header
# Unique task id; must not be empty. Re-sending the same request re-publishes its answer.
string task_id
# Where the task is, in metres in the common map frame.
geometry_msgs/Point target
# Sub-tasks; the task's requirement is the sum of theirs (at least one positive entry).
SubTask[] subtasks
# Locational constraints on the capability distribution.
LocationalConstraint[] locational_constraints
# Most robots allowed in the coalition (0: no limit).
uint32 max_robots
# Latest arrival time allowed in seconds (0: no limit).
float64 max_time
# Highest total deployment cost allowed (0: no limit).
float64 max_cost
# Filtering rule: lowest battery a candidate may have, in [0, 1] (< 0: the node's default).
float32 min_battery
# PROMETHEE II criteria weights (all 0: the node's default). Non-negative.
float64 weight_time
float64 weight_cost
float64 weight_robots
# What feasibility means with several sub-tasks. COVERAGE_DEFAULT: the node's
# parameter `coverage` (default subtasks). COVERAGE_TASK: the paper's model (the whole
# coalition covers the sum of the sub-tasks). COVERAGE_SUBTASKS: every sub-task is
# staffed by its own team that covers that sub-task's requirement and constraints.
uint8 COVERAGE_DEFAULT=0
uint8 COVERAGE_TASK=1
uint8 COVERAGE_SUBTASKS=2
uint8 coverage
# Urgency: larger is more urgent (0: routine). Requests pending together are
# planned together, higher priority first; with the parameter `preemption` on, a
# request may take members of committed tasks of strictly lower priority.
uint8 priority
# Latest arrival of the coalition's last member, in seconds from when the node plans
# the request (0: none). A hard limit like max_time; the smaller of the two applies.
float64 deadline
