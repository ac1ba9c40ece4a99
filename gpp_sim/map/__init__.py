"""Maps and cost maps: occupancy grids (ROS map_server, MovingAI), grid geometry, the costmap_2d
static and inflation layers, footprints on the grid, map edits and generated maps."""
