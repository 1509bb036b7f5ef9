float32[3] position
float32[3] rate_limits
