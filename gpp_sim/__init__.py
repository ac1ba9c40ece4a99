"""gpp_sim: the Bidirectional A* / quadratic-potential global planner of Ahmed et al.
with ROS-compatible maps and cost maps, and a MuJoCo TurtleBot3 Burger closed loop."""

__version__ = "0.1.0"
