# Closed-loop courses (scenarios/course.py). Degrees in YAML; metres; world z up.
# The first course is the paper's (seed paper 001, Fig. 16 and Table 4): start, a box, a human,
# stairs up and down, goal. Its layout is read off Fig. 16 only qualitatively (the paper gives no
# dimensions): ~17 m from start to goal, box first, then a person walking across, then the stairs.
courses:
  - id: fig16
    description: "paper Fig. 16: box, walking human, small two-wheeled robot, stair block (up, landing, down), goal"
    start: [0.0, 0.0, 0.0]
    goal: [17.0, 0.0]
    goal_tolerance_m: 0.4
    time_limit_s: 240.0
    lighting: outdoor_day
    obstacles:
      - {kind: box, x_m: 3.5, y_m: 0.0, size_m: [0.5, 0.5, 0.6], colour: [0.62, 0.48, 0.30]}   # cardboard box
    movers:
      # a person walking into the route towards the chair (0.5 m/s), standing 6 s, walking back out
      - {kind: human, waypoints: [[11.0, -3.0], [8.5, 0.0]], speed_mps: 0.5, pause_s: 6.0}
      # the small two-wheeled robot of the paper's dynamic-obstacle test, 0.3 m/s
      - {kind: two_wheel_robot, waypoints: [[11.0, 2.0], [11.0, -2.0]], speed_mps: 0.3, start_delay_s: 5.0}
    stairs: {x_m: 13.0, y_m: 0.0, steps: 3, riser_m: 0.06, tread_m: 0.30, landing_m: 1.2, width_m: 1.4}
    climb_stairs: false
    extent_m: [-3.0, -6.0, 20.0, 6.0]
  - id: corridor_human
    description: "a person walking towards the chair along its route, then away"
    start: [0.0, 0.0, 0.0]
    goal: [12.0, 0.0]
    time_limit_s: 180.0
    lighting: bright_indoor
    movers:
      - {kind: human, waypoints: [[9.0, 0.2], [4.0, 0.2]], speed_mps: 0.5, pause_s: 3.0, start_delay_s: 2.0}
    extent_m: [-3.0, -5.0, 15.0, 5.0]
  - id: boxes
    description: "three static boxes across the route"
    start: [0.0, 0.0, 0.0]
    goal: [12.0, 0.0]
    time_limit_s: 180.0
    obstacles:
      - {kind: box, x_m: 3.0, y_m: 0.3, size_m: [0.5, 0.5, 0.6]}
      - {kind: box, x_m: 6.0, y_m: -0.4, size_m: [0.6, 0.8, 0.5]}
      - {kind: box, x_m: 9.0, y_m: 0.5, size_m: [0.4, 0.6, 0.7]}
    extent_m: [-3.0, -5.0, 15.0, 5.0]
