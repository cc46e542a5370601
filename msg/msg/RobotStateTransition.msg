# One change of a robot's state, published by the node.
std_msgs/Header header
# Robot id.
string robot_id
# Not in any task, available.
uint8 IDLE=0
# Locked while an optimization that may use it runs.
uint8 ALLOCATED=1
# Performing a task.
uint8 BUSY=2
# Silent for longer than stale_after_s.
uint8 OFFLINE=3
# State before the change.
uint8 from_state
# State after the change.
uint8 to_state
# Task concerned (empty when none).
string task_id
# Why the change happened.
string reason
# The term of the active instance that published this (clients ignore an
# output of a lower term than the highest they have seen).
uint32 term
