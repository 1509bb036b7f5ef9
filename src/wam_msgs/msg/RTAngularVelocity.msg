#Unit is rad/s
std_msgs/Header header
float64[3] direction
float64 magnitude

