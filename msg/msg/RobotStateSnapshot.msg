# One chunk of a snapshot of every robot's current state
# (coalition/robot_states_snapshot, reliable, transient local).
# A snapshot is published in chunks of at most 1000 robots when the fleet
# state changed, at most every few seconds; a client assembles the chunks
# 0..chunks-1 of the highest snapshot number, then applies the
# coalition/robot_states transitions stamped after the snapshot's header.
std_msgs/Header header
# Snapshot number (increases with every snapshot the node publishes).
uint32 snapshot
# This chunk's index, 0..chunks-1.
uint32 chunk
uint32 chunks
# Robots in the whole snapshot.
uint32 robots
# Parallel arrays: robot, state (RobotStateTransition's IDLE=0, ALLOCATED=1,
# BUSY=2, OFFLINE=3) and task id (empty when none).
string[] robot_ids
uint8[] states
string[] task_ids
