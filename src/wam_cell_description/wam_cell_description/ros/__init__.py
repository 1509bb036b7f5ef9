"""ROS helpers shared by every node of the cell: the main() idiom, parameters, conversions."""
