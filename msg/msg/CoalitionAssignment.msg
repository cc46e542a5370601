# The node's answer to a TaskRequest (reliable, transient local).
std_msgs/Header header
# Task id of the request answered.
string task_id
# A coalition was formed and its members are BUSY.
uint8 ASSIGNED=0
# The request was valid but no coalition passes the constraints and thresholds.
uint8 INFEASIBLE=1
# The request was invalid; `reason` names the field.
uint8 REJECTED=2
# ASSIGNED, INFEASIBLE or REJECTED.
uint8 status
# Why (INFEASIBLE: which rule removed what; REJECTED: the field and what is wrong).
string reason
# Ids of all members (sorted).
string[] robot_ids
# Members split among the sub-tasks.
SubTaskAssignment[] subtasks
# Objectives of the selected coalition: arrival time of the last member (s).
float64 time
# Total deployment cost.
float64 cost
# Number of members.
uint32 robot_count
# Number of candidates after filtering.
uint32 candidates
# Size of the feasible Pareto front found.
uint32 front_size
# Optimizer wall time in seconds.
float64 solve_seconds
# Algorithm used (qmopso, nsga2, spea2).
string algorithm
# 0 for the answer to the request; each coalition repair of the same task (a
# member went OFFLINE, or a TaskEvent FAILED named members) publishes the
# revised assignment with the next number. A revision that cannot restore the
# task is INFEASIBLE, lists the members that remain (still BUSY) and says why.
uint32 revision
# The term of the active instance that published this (clients ignore an
# output of a lower term than the highest they have seen).
uint32 term
