std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[4] rate_limits

