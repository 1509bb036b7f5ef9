std_msgs/Header header
geometry_msgs/Point point
float64[3] rate_limits 

