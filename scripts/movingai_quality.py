"""Gradient-path quality on MovingAI point-robot scenarios: the exact one-way potential
(astar-pf ``heuristic: none``) vs gpp, mean and worst length / octile optimum, rows above 1.02.

    python scripts/movingai_quality.py

(``navfn`` is the faithful ROS port now, whose nx*4 step limit truncates long plans, so it is
no longer the reference here.)
"""
import numpy as np
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.planner import make_planner
from gpp_sim.experiments.scenarios import load_movingai_scen
from pathlib import Path
for name in ['den312d','room-64-64-8','maze-128-128-1','Berlin_0_256.map']:
    mp='../shared/extmaps/movingai/'+(name if name.endswith('.map') else name+'.map')
    occ=OccupancyMap.load(mp); cm=Costmap.from_occupancy(occ, CostmapParams(robot_radius=0, inflation_radius=0))
    sc=[s for s in load_movingai_scen(Path('../shared/extmaps/movingai/'+name+'.scen'), map_path=mp) if s.optimal_length and s.optimal_length>=10]
    row=[name, len(sc)]
    for nm,kw in [('astar-pf',{'heuristic':'none'}),('gpp',{})]:
        p=make_planner(nm,**kw)
        r=np.array([p.plan(cm,s.start,s.goal).path_length_m/s.optimal_length for s in sc])
        row += [f"{nm}{kw}: mean {r.mean():.4f} worst {r.max():.4f} >1.02: {(r>1.02).sum()}"]
    print(*row, sep=' | ')
