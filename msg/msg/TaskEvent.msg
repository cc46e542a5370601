# Operator or robot report on a task; releases members back to IDLE.
std_msgs/Header header
# Task id.
string task_id
# The task was completed.
uint8 COMPLETED=0
# The task failed.
uint8 FAILED=1
# The task was cancelled.
uint8 CANCELLED=2
# COMPLETED, FAILED or CANCELLED.
uint8 event
# Members concerned (empty: every member of the task).
string[] robot_ids
