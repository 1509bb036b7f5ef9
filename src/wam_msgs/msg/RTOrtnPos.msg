float32[4] orientation
float32[4] rate_limits
