"""Nav2's servers: the one parameter tree read from Nav2 files; cost-map layers; the planner and
controller servers with their checkers and controllers (RPP, DWB, MPPI), path handler, velocity
smoother and collision monitor; the behavior server; the BT navigator and its tree."""
