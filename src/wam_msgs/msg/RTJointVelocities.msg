#Joint Velocities are in radians per second
std_msgs/Header header
float64[] velocities


