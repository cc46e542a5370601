# Battery state of a robot (periodic, best effort).
std_msgs/Header header
# Robot id, as in RobotCapabilities.
string robot_id
# Charge in [0, 1], as in sensor_msgs/BatteryState.percentage.
float32 percentage
