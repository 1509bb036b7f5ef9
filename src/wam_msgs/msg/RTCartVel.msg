float32[3] direction
float32    magnitude
