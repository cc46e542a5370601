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
