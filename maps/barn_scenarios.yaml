# BARN worlds (../shared/extmaps/barn, see SOURCES.md there), made by scripts/make_barn_scenarios.py.
# Start and goal: the ends of each world's reference path path_N.npy, cell (r, c) -> 
# (x, y) = (-4.425 + 0.15 r, 5.175 + 0.15 c); driving along +y (yaw pi/2).
# optimal_length = reference path length (m); optimal time = optimal_length / 0.22 m/s.
scenarios:
  - id: barn-0-gpp
    map: ../../shared/extmaps/barn/barn_0.yaml
    start: [-0.5250, 5.1750, 1.570796]
    goal: [-1.7250, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 7.3926
  - id: barn-0-navfn
    map: ../../shared/extmaps/barn/barn_0.yaml
    start: [-0.5250, 5.1750, 1.570796]
    goal: [-1.7250, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 7.3926
  - id: barn-20-gpp
    map: ../../shared/extmaps/barn/barn_20.yaml
    start: [-2.4750, 5.1750, 1.570796]
    goal: [-0.6750, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 5.2713
  - id: barn-20-navfn
    map: ../../shared/extmaps/barn/barn_20.yaml
    start: [-2.4750, 5.1750, 1.570796]
    goal: [-0.6750, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 5.2713
  - id: barn-50-gpp
    map: ../../shared/extmaps/barn/barn_50.yaml
    start: [-3.2250, 5.1750, 1.570796]
    goal: [-1.1250, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 6.2228
  - id: barn-50-navfn
    map: ../../shared/extmaps/barn/barn_50.yaml
    start: [-3.2250, 5.1750, 1.570796]
    goal: [-1.1250, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 6.2228
  - id: barn-100-gpp
    map: ../../shared/extmaps/barn/barn_100.yaml
    start: [-2.4750, 5.1750, 1.570796]
    goal: [-3.0750, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 4.9713
  - id: barn-100-navfn
    map: ../../shared/extmaps/barn/barn_100.yaml
    start: [-2.4750, 5.1750, 1.570796]
    goal: [-3.0750, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 4.9713
  - id: barn-115-gpp
    map: ../../shared/extmaps/barn/barn_115.yaml
    start: [-1.1250, 5.1750, 1.570796]
    goal: [-1.1250, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 5.0592
  - id: barn-115-navfn
    map: ../../shared/extmaps/barn/barn_115.yaml
    start: [-1.1250, 5.1750, 1.570796]
    goal: [-1.1250, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 5.0592
  - id: barn-150-gpp
    map: ../../shared/extmaps/barn/barn_150.yaml
    start: [-1.7250, 5.1750, 1.570796]
    goal: [-1.2750, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 5.1213
  - id: barn-150-navfn
    map: ../../shared/extmaps/barn/barn_150.yaml
    start: [-1.7250, 5.1750, 1.570796]
    goal: [-1.2750, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 5.1213
  - id: barn-200-gpp
    map: ../../shared/extmaps/barn/barn_200.yaml
    start: [-2.4750, 5.1750, 1.570796]
    goal: [-2.7750, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 4.9349
  - id: barn-200-navfn
    map: ../../shared/extmaps/barn/barn_200.yaml
    start: [-2.4750, 5.1750, 1.570796]
    goal: [-2.7750, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 4.9349
  - id: barn-250-gpp
    map: ../../shared/extmaps/barn/barn_250.yaml
    start: [-2.1750, 5.1750, 1.570796]
    goal: [-2.4750, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 4.8471
  - id: barn-250-navfn
    map: ../../shared/extmaps/barn/barn_250.yaml
    start: [-2.1750, 5.1750, 1.570796]
    goal: [-2.4750, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 4.8471
  - id: barn-268-gpp
    map: ../../shared/extmaps/barn/barn_268.yaml
    start: [-2.3250, 5.1750, 1.570796]
    goal: [-3.0750, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 5.2092
  - id: barn-268-navfn
    map: ../../shared/extmaps/barn/barn_268.yaml
    start: [-2.3250, 5.1750, 1.570796]
    goal: [-3.0750, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 5.2092
  - id: barn-299-gpp
    map: ../../shared/extmaps/barn/barn_299.yaml
    start: [-0.8250, 5.1750, 1.570796]
    goal: [-0.6750, 9.5250, 1.570796]
    planner: gpp
    optimal_length: 4.6607
  - id: barn-299-navfn
    map: ../../shared/extmaps/barn/barn_299.yaml
    start: [-0.8250, 5.1750, 1.570796]
    goal: [-0.6750, 9.5250, 1.570796]
    planner: navfn
    optimal_length: 4.6607
