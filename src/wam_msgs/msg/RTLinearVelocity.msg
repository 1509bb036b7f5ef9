#Velocity is in m/s
std_msgs/Header header
float64[3] direction
float64 magnitude

