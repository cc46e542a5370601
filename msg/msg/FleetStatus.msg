# Periodic summary of the node's fleet state (1 Hz by default).
std_msgs/Header header
# Robots with at least one message received.
uint32 robots_known
# Robots per state.
uint32 idle
uint32 allocated
uint32 busy
uint32 offline
# Requests waiting for the optimizer.
uint32 tasks_queued
# Tasks with BUSY members.
uint32 tasks_active
