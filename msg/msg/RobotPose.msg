# Position of a robot (periodic, best effort).
std_msgs/Header header
# Robot id, as in RobotCapabilities.
string robot_id
# Position in metres in the common map frame.
geometry_msgs/Point position
