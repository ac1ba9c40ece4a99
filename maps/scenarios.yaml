# Long closed-loop scenarios on the project's own maps (x, y in metres, yaw in radians).
# The first entry is the default job of `gpp-sim run`.
scenarios:
  - id: hospital-south-ward-to-north-room
    map: hospital.yaml
    start: [33.0, 5.0, 1.57]
    goal: [14.0, 21.0, 3.14]
  - id: hospital-lobby-to-east-wing
    map: hospital.yaml
    start: [2.5, 12.0, 0.0]
    goal: [52.0, 11.75, 1.57]
  - id: hospital-north-room-to-lobby
    map: hospital.yaml
    start: [44.0, 16.0, -1.57]
    goal: [6.0, 2.0, 3.14]
  - id: corridors_1-west-to-east-lab
    map: corridors_1.yaml
    start: [3.0, 8.0, 1.57]
    goal: [57.0, 5.0, 0.0]
  - id: corridors_1-store-to-north-office
    map: corridors_1.yaml
    start: [10.0, 1.2, 0.0]
    goal: [40.0, 14.5, 1.57]
  - id: corridors_1-office-to-office
    map: corridors_1.yaml
    start: [6.0, 6.0, 3.14]
    goal: [45.0, 5.2, -1.57]
  - id: corridors_2-west-to-east-lab
    map: corridors_2.yaml
    start: [3.0, 10.0, -1.57]
    goal: [56.0, 5.0, 3.14]
  - id: corridors_2-north-office-to-store
    map: corridors_2.yaml
    start: [12.0, 15.8, 0.0]
    goal: [41.5, 1.1, 0.0]
  - id: corridors_2-lab-to-west
    map: corridors_2.yaml
    start: [43.0, 5.5, 1.57]
    goal: [3.0, 14.0, 3.14]
  - id: small-across-the-door
    map: small.yaml
    start: [1.0, 1.0, 0.0]
    goal: [6.5, 4.0, 1.57]
  - id: small-back
    map: small.yaml
    start: [7.0, 0.8, 3.14]
    goal: [1.0, 5.0, -1.57]
  - id: small-around-the-box
    map: small.yaml
    start: [0.8, 3.0, 1.57]
    goal: [3.2, 5.3, 0.0]
