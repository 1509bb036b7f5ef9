float32[3] angular
float32	   magnitude
