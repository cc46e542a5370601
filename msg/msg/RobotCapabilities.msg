# What a robot can do. Published once per robot (reliable, transient local).
std_msgs/Header header
# Unique robot id; must not be empty.
string robot_id
# Sensing quantities s_i (one non-negative real per sensing kind; length r of the fleet).
float64[] sensing
# Actuating quantities a_i (one non-negative real per actuating kind; length d of the fleet).
float64[] actuating
# Travel speed in m/s (> 0).
float64 speed
# Deployment cost (>= 0, unitless).
float64 deployment_cost
