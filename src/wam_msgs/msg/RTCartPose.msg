std_msgs/Header header
geometry_msgs/Point point
geometry_msgs/Quaternion orientation
float64[3] position_rate_limits
float64[4] orientation_rate_limits
