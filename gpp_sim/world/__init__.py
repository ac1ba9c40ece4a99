"""The MuJoCo world: the scene built from a cost map's solid cells, the TurtleBot3 Burger, the lidar
and its ray caster, the collision pool, obstacles, actors and people (SimWorld holds them)."""
